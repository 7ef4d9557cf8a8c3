"""The simulated autopilot (`simulate-serve`'s MAVLink side) behaves as ArduPilot GUIDED and
PX4 OFFBOARD do where a flight depends on it; each rule in both dialects, spoken to over
UDP by a plain pymavlink ground station."""
import contextlib
import socket
import threading
import time
from types import SimpleNamespace

import pytest
from pymavlink import mavutil

from uavpatrol.link import mavproto as mp
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mav_vehicle import MavlinkVehicleEndpoint
from uavpatrol.sim.server import SimVehicle

from link_helpers import free_port

MAV = mavutil.mavlink


@contextlib.contextmanager
def autopilot(dialect, start_flying=False, prearm_wait_s=0.0):
    """A SimVehicle stepped at 10 Hz (standing still) behind the MAVLink endpoint, and a GCS."""
    port = free_port(socket.SOCK_DGRAM)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245, source_component=191)
    vehicle = SimVehicle(GeoOrigin(47.0, 8.0), 60.0, start_flying, prearm_wait_s)
    stop = threading.Event()

    def step():
        t = 0.0
        while not stop.is_set():
            vehicle.update(t, 0.1, 0.0, 0.0, 0.0, (0.0, 0.0), 0.0, 90.0)
            t += 0.1
            stop.wait(0.1)

    threading.Thread(target=step, daemon=True).start()
    endpoint = MavlinkVehicleEndpoint(vehicle, f"udpout:127.0.0.1:{port}", dialect).start()
    try:
        assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0) is not None
        yield SimpleNamespace(vehicle=vehicle, gcs=gcs, dialect=dialect)
    finally:
        stop.set()
        endpoint.close()
        gcs.close()


def command(ap, cmd, *params, texts=None):
    """COMMAND_LONG ``cmd``; its COMMAND_ACK result (STATUSTEXTs on the way go to ``texts``)."""
    p = list(params) + [0.0] * (7 - len(params))
    ap.gcs.mav.command_long_send(1, 1, cmd, 0, *p)
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        msg = ap.gcs.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.2)
        if msg is not None and msg.get_type() == "STATUSTEXT" and texts is not None:
            texts.append(msg.text)
        elif msg is not None and msg.get_type() == "COMMAND_ACK" and msg.command == cmd:
            return msg.result
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def velocity_mode(ap):
    custom, main, sub = mp.custom_mode_for(ap.dialect, "velocity")
    params = (main, sub) if ap.dialect == "px4" else (custom,)
    return command(ap, MAV.MAV_CMD_DO_SET_MODE, mp.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, *params)


def setpoint(ap, forward_mps=0.0):
    sp = mp.setpoint_from_body(forward_mps, 0.0, 0.0)
    ap.gcs.mav.set_position_target_local_ned_send(0, 1, 1, sp.coordinate_frame, sp.type_mask, 0, 0, 0,
                                                  sp.vx, sp.vy, sp.vz, 0, 0, 0, 0, sp.yaw_rate)


def stream(ap, seconds, forward_mps=0.0):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        setpoint(ap, forward_mps)
        time.sleep(0.05)


def take_off(ap, altitude_m):
    target = altitude_m + 488.0 if ap.dialect == "px4" else altitude_m  # PX4 takes it AMSL
    return command(ap, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), target)


@pytest.mark.parametrize("dialect", ["ardupilot", "px4"])
def test_setpoints_during_a_takeoff_end_the_climb_on_ardupilot_only(dialect):
    with autopilot(dialect) as ap:
        if dialect == "ardupilot":
            assert velocity_mode(ap) == MAV.MAV_RESULT_ACCEPTED  # GUIDED on the ground
        assert command(ap, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
        assert take_off(ap, 10.0) == MAV.MAV_RESULT_ACCEPTED
        stream(ap, 0.5)  # zero-velocity setpoints, as a runtime holding the drone sends
        before = ap.vehicle.snapshot()
        stream(ap, 0.5)
        after = ap.vehicle.snapshot()
        if dialect == "ardupilot":
            # GUIDED's take-off ended at the first setpoint: it stays on (or just above) the ground
            assert after.mode == "velocity" and after.altitude_m == before.altitude_m < 1.0
        else:
            # PX4 flies AUTO_TAKEOFF and ignores offboard setpoints until OFFBOARD
            assert after.mode == "takeoff" and after.altitude_m > before.altitude_m > 0.5


@pytest.mark.parametrize("dialect", ["ardupilot", "px4"])
def test_the_velocity_mode_needs_a_prior_setpoint_stream_on_px4_only(dialect):
    with autopilot(dialect, start_flying=True) as ap:
        first = velocity_mode(ap)
        if dialect == "px4":
            assert first == MAV.MAV_RESULT_DENIED  # PX4: OFFBOARD refused without setpoints
            stream(ap, 0.3)
            assert velocity_mode(ap) == MAV.MAV_RESULT_ACCEPTED
        else:
            assert first == MAV.MAV_RESULT_ACCEPTED  # ArduPilot: GUIDED at once
        time.sleep(0.25)  # the next simulator step publishes it
        assert ap.vehicle.snapshot().mode == "velocity"


@pytest.mark.parametrize("dialect,refusal", [("ardupilot", MAV.MAV_RESULT_FAILED), ("px4", MAV.MAV_RESULT_DENIED)])
def test_a_refused_arm_comes_with_the_pre_arm_reason(dialect, refusal):
    with autopilot(dialect, prearm_wait_s=1.5) as ap:
        texts = []
        assert command(ap, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, texts=texts) == refusal
        assert texts == [mp.PREARM_TEXT[dialect]]
        assert not ap.vehicle.snapshot().armed
        time.sleep(1.6)
        assert command(ap, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("dialect,runs_on_s,then", [("ardupilot", 3.0, "velocity"), ("px4", 1.0, "hold")])
def test_the_last_setpoint_runs_on_for_the_timeout_when_the_companion_dies(dialect, runs_on_s, then):
    with autopilot(dialect, start_flying=True) as ap:
        stream(ap, 0.3)
        assert velocity_mode(ap) == MAV.MAV_RESULT_ACCEPTED
        stream(ap, 0.3, forward_mps=5.0)
        died = time.monotonic()
        samples = []
        while time.monotonic() - died < runs_on_s + 0.5:
            samples.append((time.monotonic() - died, ap.vehicle.command(0.0, 0.0, 0.0)[0], ap.vehicle.snapshot().mode))
            time.sleep(0.05)
        assert all(forward == 5.0 for t, forward, _ in samples if t < runs_on_s - 0.15)  # flown on ...
        assert all(forward == 0.0 for t, forward, _ in samples if t > runs_on_s + 0.25)  # ... then stopped
        assert samples[-1][2] == then  # ArduPilot stays GUIDED; PX4 leaves OFFBOARD for hold
