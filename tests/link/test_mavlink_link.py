"""The MAVLink link against a scripted autopilot (a pymavlink socket) and the simulated one:
range checks before storing, telemetry age, one autopilot only, STATUSTEXT, our system id,
arming retried with its reason, and return home / landing confirmed by the mode."""
import contextlib
import socket
import threading
import time

import pytest
from pymavlink import mavutil

from uavpatrol.link import mavproto as mp
from uavpatrol.link.base import LinkError
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mav_vehicle import MavlinkVehicleEndpoint
from uavpatrol.link.mavlink import GCS_SYSTEM_ID, MavlinkLink
from uavpatrol.sim.server import SimVehicle

from link_helpers import free_port

MAV = mavutil.mavlink
OFFBOARD = 6 << 16
RTL = (4 << 16) | (5 << 24)


class ScriptedAutopilot:
    """A PX4 heartbeat (mode ``custom_mode``) at 5 Hz and, while ``positions``, a position and
    attitude at 20 Hz, sent to the link's port; everything the link sends back is kept."""

    def __init__(self, port: int, system_id: int = 1):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=system_id,
                                               source_component=1)
        self.custom_mode, self.positions = OFFBOARD, True
        self.received: list = []
        self.ignore_rtl = 0
        self.stop = threading.Event()
        threading.Thread(target=self._send, daemon=True).start()
        threading.Thread(target=self._receive, daemon=True).start()

    def _send(self):
        tick = 0
        while not self.stop.is_set():
            if tick % 4 == 0:
                self.conn.mav.heartbeat_send(2, 12, 128 | 1, self.custom_mode, 4)
            if self.positions:
                self.conn.mav.local_position_ned_send(0, 10.0, 20.0, -60.0, 0.0, 0.0, 0.0)
                self.conn.mav.attitude_send(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            tick += 1
            self.stop.wait(0.05)

    def _receive(self):
        while not self.stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is None:
                continue
            self.received.append(msg)
            if msg.get_type() == "COMMAND_LONG" and msg.command == MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                if self.ignore_rtl > 0:  # as if lost on the way
                    self.ignore_rtl -= 1
                else:
                    self.custom_mode = RTL

    def of(self, kind):
        return [m for m in list(self.received) if m.get_type() == kind]

    def close(self):
        self.stop.set()
        time.sleep(0.15)
        self.conn.close()


@contextlib.contextmanager
def scripted_link():
    port = free_port(socket.SOCK_DGRAM)
    ap = ScriptedAutopilot(port)
    link = MavlinkLink(f"udp://127.0.0.1:{port}")
    link.connect(5.0)
    try:
        time.sleep(0.3)
        yield ap, link, port
    finally:
        link.disconnect()
        ap.close()


def test_one_out_of_range_battery_is_refused_and_positions_go_on():
    with scripted_link() as (ap, link, _):
        assert link.telemetry().battery_percent == 100.0
        link.take_events()
        ap.conn.mav.sys_status_send(0, 0, 0, 500, 12000, -1, 110, 0, 0, 0, 0, 0, 0)  # a battery of 110 %
        time.sleep(0.3)
        refused = [d for kind, d in link.take_events() if kind == "malformed_input"]
        assert len(refused) == 1 and "battery_percent = 110" in refused[0]
        before = link.telemetry().time_s
        time.sleep(0.2)
        assert link.telemetry().time_s > before and link.telemetry().battery_percent == 100.0  # not poisoned
        assert time.monotonic() - link.last_heard_s() < 0.2


def test_heartbeats_without_positions_count_as_silence():
    with scripted_link() as (ap, link, _):
        ap.positions = False
        time.sleep(1.5)  # heartbeats keep coming at 5 Hz
        assert time.monotonic() - link.last_heard_s() > 1.3


def test_only_the_autopilot_is_read_and_answered_and_we_are_system_245():
    with scripted_link() as (ap, link, port):
        squatter = ScriptedAutopilot(port)  # same system id, another address
        squatter.conn.mav.local_position_ned_send(0, 500.0, 500.0, -60.0, 0.0, 0.0, 0.0)
        try:
            time.sleep(0.5)
            link.send_velocity(1.0, 0.0, 0.0)
            time.sleep(0.5)
            assert (link.telemetry().x_m, link.telemetry().y_m) == (20.0, 10.0)
            assert squatter.received == []  # neither setpoints nor heartbeats went to it
            assert ap.of("SET_POSITION_TARGET_LOCAL_NED")
            heartbeats = ap.of("HEARTBEAT")
            assert heartbeats and {h.get_srcSystem() for h in heartbeats} == {GCS_SYSTEM_ID}
            ignored = [d for kind, d in link.take_events() if "not the autopilot" in d]
            assert len(ignored) == 1  # reported once
        finally:
            squatter.close()


def test_statustext_warnings_become_events():
    with scripted_link() as (ap, link, _):
        link.take_events()
        ap.conn.mav.statustext_send(MAV.MAV_SEVERITY_CRITICAL, b"EKF3 IMU0 emergency yaw reset")
        ap.conn.mav.statustext_send(MAV.MAV_SEVERITY_INFO, b"just chatter")
        time.sleep(0.3)
        assert [e for e in link.take_events() if e[0] == "autopilot_text"] == [
            ("autopilot_text", f"{link.name}: EKF3 IMU0 emergency yaw reset")]


def test_return_home_is_resent_until_the_mode_shows_it():
    with scripted_link() as (ap, link, _):
        ap.ignore_rtl = 2
        link.return_home()
        link.disconnect()  # waits for the autopilot's RTL
        assert ap.custom_mode == RTL and len(ap.of("COMMAND_LONG")) >= 3
        assert mp.flight_mode_of("px4", ap.custom_mode) == "return"


@contextlib.contextmanager
def simulated_autopilot(dialect, prearm_wait_s):
    port = free_port(socket.SOCK_DGRAM)
    vehicle = SimVehicle(GeoOrigin(47.0, 8.0), 60.0, start_flying=False, prearm_wait_s=prearm_wait_s)
    stop = threading.Event()

    def step():
        t = 0.0
        while not stop.is_set():
            vehicle.update(t, 0.1, 0.0, 0.0, 0.0, (0.0, 0.0), 0.0, 90.0)
            t += 0.1
            stop.wait(0.1)

    threading.Thread(target=step, daemon=True).start()
    endpoint = MavlinkVehicleEndpoint(vehicle, f"udpout:127.0.0.1:{port}", dialect).start()
    link = MavlinkLink(f"udp://127.0.0.1:{port}", geo_origin=GeoOrigin(47.0, 8.0))
    try:
        link.connect(5.0)
        yield vehicle, link
    finally:
        link.disconnect()
        stop.set()
        endpoint.close()


@pytest.mark.parametrize("dialect", ["ardupilot", "px4"])
def test_a_refused_arm_is_retried_and_its_reason_named(dialect):
    with simulated_autopilot(dialect, prearm_wait_s=60.0) as (vehicle, link):
        with pytest.raises(LinkError, match=f"refused to arm for .* s: {mp.PREARM_TEXT[dialect]}"):
            link.arm_and_takeoff(6.0, timeout_s=3.0)
        assert not vehicle.snapshot().armed
    with simulated_autopilot(dialect, prearm_wait_s=2.0) as (vehicle, link):
        link.arm_and_takeoff(6.0, timeout_s=20.0)  # refused for 2 s, then armed
        assert vehicle.snapshot().armed and abs(link.telemetry().altitude_m - 6.0) <= 0.1
        assert link.telemetry().mode == "velocity"
