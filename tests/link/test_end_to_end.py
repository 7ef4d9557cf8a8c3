"""One patrol flown by the oracle over each link to the simulator server: the sim protocol,
MAVLink (as PX4 and as ArduPilot), and the DJI-app protocol give the same patrol scores."""
import socket

import pytest

from uavpatrol.link.djiapp_vehicle import DjiAppEndpoint
from uavpatrol.link.djiapp import DjiAppLink
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mavlink import MavlinkLink
from uavpatrol.link.sim import SimLink

from link_helpers import Flight, check_flight, free_port, sim_server

FLIGHT_S = 6.0


def _fly(world, kind, altitude_m=60.0):
    mav_port, station_port = free_port(socket.SOCK_DGRAM), free_port()
    config = {"sim": dict(sim_port=0),
              "px4": dict(sim_port=None, mavlink=f"udpout:127.0.0.1:{mav_port}", video_port=0),
              "ardupilot": dict(sim_port=None, mavlink=f"udpout:127.0.0.1:{mav_port}", autopilot="ardupilot",
                                video_port=0, start_flying=False),
              "px4-ground": dict(sim_port=None, mavlink=f"udpout:127.0.0.1:{mav_port}", video_port=0,
                                 start_flying=False),
              "dji": dict(sim_port=None, dji_app_port=0, dji_station_port=station_port, video_port=0)}[kind]
    home = GeoOrigin(*world.origin_lat_lon)
    with sim_server(world, **config) as server:
        if kind == "sim":
            link = SimLink("127.0.0.1", server.sim_server.port)
        elif kind in ("px4", "ardupilot", "px4-ground"):
            link = MavlinkLink(f"udp://127.0.0.1:{mav_port}", video_url=server.video_server.url, geo_origin=home)
        else:
            app = next(e for e in server.endpoints if isinstance(e, DjiAppEndpoint))
            link = DjiAppLink("127.0.0.1", app.app_port, telemetry_port=station_port,
                              video_url=server.video_server.url, geo_origin=home)
        link.connect(10.0)
        try:
            link.arm_and_takeoff(altitude_m, timeout_s=20.0)
            flight = Flight(link, world, FLIGHT_S).run()
        finally:
            link.disconnect()
        return flight, server.mean_scores(), server


@pytest.fixture(scope="module")
def flights(world):
    return {kind: _fly(world, kind) for kind in ("sim", "px4", "dji")}


def test_each_link_flies_the_patrol_safely_and_replays(flights):
    for kind, (flight, scores, server) in flights.items():
        check_flight(flight)
        policy = [c for c in flight.of("command") if c.source == "policy"]
        assert len(policy) >= 0.7 * FLIGHT_S * 10, (kind, len(policy))
        assert max(c.forward_mps for c in policy) > 5.0, kind  # it really flew
        assert not flight.faults("link_lost") and not flight.faults("malformed_input"), kind
        assert len(server.scores) >= 0.7 * FLIGHT_S * 10, kind


def test_links_give_the_same_patrol_scores_within_two_points(flights):
    scores = {kind: s for kind, (_, s, _) in flights.items()}
    for kind, (direction, translation) in scores.items():
        assert direction > 95.0 and translation > 95.0, (kind, direction, translation)
    for axis in (0, 1):
        values = [s[axis] for s in scores.values()]
        assert max(values) - min(values) <= 2.0, scores


def test_mavlink_modes_on_px4_offboard(flights):
    flight, _, _ = flights["px4"]
    modes = {t.mode for t in flight.of("telemetry")}
    assert modes == {"velocity"}, modes  # OFFBOARD held through the flight (setpoints streamed)
    assert all(t.armed for t in flight.of("telemetry"))


@pytest.mark.parametrize("kind", ["ardupilot", "px4-ground"])
def test_takes_off_from_the_ground_to_within_half_a_metre(world, monkeypatch, kind):
    """ArduPilot GUIDED (no setpoints during the climb: they would end it) and PX4 (setpoints
    streamed before OFFBOARD) both climb to the asked altitude, not 95 % of it."""
    monkeypatch.setattr(__import__(__name__), "FLIGHT_S", 1.5)
    flight, _, _ = _fly(world, kind, altitude_m=9.0)  # from the ground: 3 s of climbing
    telemetry = flight.of("telemetry")
    assert abs(telemetry[0].altitude_m - 9.0) <= 0.5 and abs(telemetry[-1].altitude_m - 9.0) <= 0.5
    assert {t.mode for t in telemetry} == {"velocity"} and all(t.armed for t in telemetry)
    check_flight(flight)
