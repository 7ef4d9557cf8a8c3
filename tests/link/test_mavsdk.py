"""A third-party client flies the simulated autopilot: MAVSDK (its C++ engine, from the
`mavsdk` wheel) connects to `simulate-serve`'s PX4 side and arms, sets the take-off
altitude (a parameter), takes off, flies offboard body velocity and returns, the way it
would fly a PX4."""
import math
import socket
import time

import mavsdk
import pytest
from mavsdk.plugins.action import Action
from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from link_helpers import free_port, sim_server


def wait_for(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"MAVSDK: {what} within {timeout_s:.0f} s"
        time.sleep(0.1)


@pytest.mark.slow
def test_mavsdk_arms_takes_off_flies_offboard_and_returns(world):
    port = free_port(socket.SOCK_DGRAM)
    with sim_server(world, sim_port=None, mavlink=f"udpout:127.0.0.1:{port}", start_flying=False) as server:
        client = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        assert client.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
        system = client.first_autopilot(10.0)
        assert system is not None, "MAVSDK saw no autopilot"
        action, offboard, telemetry = Action(system), Offboard(system), Telemetry(system)
        try:
            action.set_takeoff_altitude(10.0)   # PARAM_SET MIS_TAKEOFF_ALT
            assert action.get_takeoff_altitude() == pytest.approx(10.0)
            action.arm()
            action.takeoff()                    # NAV_TAKEOFF without an altitude: MIS_TAKEOFF_ALT
            wait_for(lambda: telemetry.position().relative_altitude_m >= 9.9, 20.0, "no climb to 10 m")
            assert server.vehicle.snapshot().armed and abs(server.vehicle.snapshot().altitude_m - 10.0) < 0.1

            offboard.set_velocity_body(VelocityBodyYawspeed(3.0, 0.0, 0.0, 0.0))
            offboard.start()                    # setpoints first, then OFFBOARD: accepted
            wait_for(lambda: telemetry.flight_mode() == FlightMode.OFFBOARD, 5.0, "no OFFBOARD")
            time.sleep(2.0)
            velocity = telemetry.position_velocity_ned().velocity
            assert math.hypot(velocity.north_m_s, velocity.east_m_s) == pytest.approx(3.0, abs=0.2)
            assert server.vehicle.snapshot().mode == "velocity"

            action.return_to_launch()
            wait_for(lambda: telemetry.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 5.0, "no RTL")
            assert server.vehicle.snapshot().mode == "return"
        finally:
            for plugin in (offboard, action, telemetry):
                plugin.destroy()
            client.destroy()
