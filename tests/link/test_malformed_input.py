"""Malformed, oversized and out-of-range input on every link's wire, from peers written in
the tests from the protocol descriptions (raw sockets, struct, json), never from our codecs."""
import json
import math
import socket
import struct
import threading
import time

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavpatrol.link.djiapp import DjiAppLink
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mavlink import MavlinkLink
from uavpatrol.link.sim import SimLink

from link_helpers import Flight, check_flight, free_port

HOME = GeoOrigin(47.397742, 8.545594)
JPEG = cv2.imencode(".jpg", np.full((90, 160, 3), 120, np.uint8))[1].tobytes()


def sim_packet(header, payload=b"", raw_header=None):
    head = raw_header if raw_header is not None else json.dumps(header).encode()
    return struct.pack(">II", 4 + len(head) + len(payload), len(head)) + head + payload


def telemetry(t, **patch):
    d = {"type": "telemetry", "sim_time_s": t, "x_m": 0.0, "y_m": 0.0, "altitude_m": 60.0, "yaw_rad": 0.0,
         "roll_rad": 0.0, "pitch_rad": 0.0, "forward_mps": 0.0, "right_mps": 0.0, "up_mps": 0.0, "lat_deg": 47.0,
         "lon_deg": 8.0, "battery_percent": 90.0, "battery_voltage_v": 15.0, "mode": "velocity", "armed": True}
    d.update(patch)
    return sim_packet(d)


BAD_SIM_PACKETS = [
    sim_packet(None, raw_header=b"{not json"),
    sim_packet({"type": "weather"}),
    telemetry(0.5, battery_percent=150.0),
    telemetry(0.5, x_m="far away"),
    telemetry(0.5, mode="turbo"),
    sim_packet(None, raw_header=b'{"type": "telemetry", "x_m": NaN}'),
    sim_packet({"type": "frame", "index": 1, "sim_time_s": 0.5}, b"GIF89a not a jpeg"),
    sim_packet({"type": "frame", "index": 1, "sim_time_s": 0.5}, b"\xff\xd8" + b"\x00" * 50),
    sim_packet({"type": "frame", "index": -4, "sim_time_s": 0.5}, JPEG),
]


def fake_simulator(server: socket.socket, stop: threading.Event):
    """Speaks our sim protocol from its description: hello, then 20 Hz steps with every bad
    packet interleaved once, then a 100 MB length prefix (the link must drop the stream);
    the next connection gets clean steps."""
    connection = 0
    while not stop.is_set():
        conn, _ = server.accept()
        connection += 1
        with conn:
            conn.sendall(sim_packet({"type": "hello", "protocol": 1, "rate_hz": 20, "home_lat_deg": 47.0,
                                     "home_lon_deg": 8.0}))
            for step in range(40 if connection == 1 else 10_000):
                if stop.is_set():
                    return
                t = step * 0.05
                try:
                    conn.sendall(sim_packet({"type": "frame", "index": step, "sim_time_s": t}, JPEG) + telemetry(t))
                    if connection == 1 and step < len(BAD_SIM_PACKETS):
                        conn.sendall(BAD_SIM_PACKETS[step])
                except OSError:
                    break
                time.sleep(0.05)
            else:
                conn.sendall(struct.pack(">II", 100_000_000, 10))


def test_sim_link_refuses_bad_packets_and_survives_an_oversized_one(world):
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()
    threading.Thread(target=fake_simulator, args=(server, stop), daemon=True).start()
    link = SimLink("127.0.0.1", server.getsockname()[1])
    link.connect(5.0)
    flight = Flight(link, world, 3.5).run()
    stop.set()
    link.disconnect()
    server.close()
    check_flight(flight)
    refused = flight.faults("malformed_input")
    assert len(refused) == len(BAD_SIM_PACKETS), [f.detail for f in refused]
    assert any("exceeds" in f.detail for f in flight.faults("link_lost")) and flight.faults("reconnected")
    assert all(t.battery_percent == 90.0 for t in flight.of("telemetry"))  # the bad values never got in
    assert flight.of("command")[-1].time_s > 3.3  # the loop ran to its end


def utf_frame(text: str) -> bytes:
    body = text.encode()
    return struct.pack(">H", len(body)) + body


class FakeDjiApp:
    """The authors' app as REFERENCE.md describes it: listens for missions on its port,
    connects to the station's telemetry port and sends GPS / battery JSON in writeUTF frames."""

    def __init__(self, station_port: int):
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.station_port = station_port
        self.received: list[tuple[float, dict]] = []
        self.stop = threading.Event()
        self.extra: list[bytes] = []
        threading.Thread(target=self._missions, daemon=True).start()

    def _missions(self):
        conn, _ = self.server.accept()
        threading.Thread(target=self._telemetry, daemon=True).start()
        buffer = b""
        conn.settimeout(0.1)
        while not self.stop.is_set():
            try:
                data = conn.recv(65536)
            except socket.timeout:
                continue
            if not data:
                return
            buffer += data
            while len(buffer) >= 2 and len(buffer) >= 2 + struct.unpack(">H", buffer[:2])[0]:
                n = struct.unpack(">H", buffer[:2])[0]
                self.received.append((time.monotonic(), json.loads(buffer[2:2 + n])))
                buffer = buffer[2 + n:]

    def _telemetry(self):
        sock = socket.create_connection(("127.0.0.1", self.station_port))
        while not self.stop.is_set():
            gps = {"GPS": {"lat": 47.3978, "lon": 8.5457, "altitude": 60.0, "pitch": 0.0, "roll": 0.0, "yaw": 90.0,
                           "velocityX": 0.0, "velocityY": 3.0, "velocityZ": 0.0, "signalLevel": 5},
                   "battery": {"percent": 77, "voltage": 15.1, "current": 9.0}}
            sock.sendall(utf_frame(json.dumps(gps)) + b"".join(self.extra))
            self.extra = []
            time.sleep(0.1)
        sock.close()

    def missions(self, since=0.0):
        return [m for t, m in self.received if t >= since]


def test_dji_link_against_an_app_written_from_the_protocol():
    station_port = free_port()
    app = FakeDjiApp(station_port)
    link = DjiAppLink("127.0.0.1", app.port, telemetry_port=station_port, geo_origin=HOME)
    link.connect(5.0)
    try:
        t = link.telemetry()
        east, north = HOME.to_enu(47.3978, 8.5457)
        assert (t.x_m, t.y_m) == (east, north) and t.yaw_rad == 0.0  # compass 90 = east
        assert (round(t.forward_mps, 9), round(t.right_mps, 9), t.battery_percent) == (3.0, 0.0, 77.0)
        start = time.monotonic()
        link.send_velocity(5.0, 2.0, math.radians(15.0))
        time.sleep(1.0)
        sticks = app.missions(start)
        assert sticks[0] == {"mission": 2, "yaw": pytest.approx(-0.5, abs=1e-12), "roll": 0.5, "pitch": 0.2,
                             "throttle": 0.0}
        moving = [m for m in sticks if m["roll"] == 0.5]
        zero = {"mission": 2, "yaw": 0.0, "roll": 0.0, "pitch": 0.0, "throttle": 0.0}
        # streamed (every 100 ms) while the command is < 300 ms old, then zero sticks only; how
        # many of each a loaded machine's threads manage is not what this checks
        assert moving and sticks[:len(moving)] == moving and sticks[len(moving):] and all(
            m == zero for m in sticks[len(moving):])
        before = time.monotonic()
        link.send_velocity(50.0, -50.0, -9.0, 9.0)  # far beyond the sticks: clipped to [-1, 1]
        time.sleep(0.05)
        assert app.missions(before)[0] == {"mission": 2, "yaw": 1.0, "roll": 1.0, "pitch": -1.0, "throttle": 1.0}
        link.take_events()
        app.extra = [utf_frame("this is not json"), utf_frame('{"GPS": {"lat": 200, "lon": 0, "altitude": 1, '
                                                              '"yaw": 0}}'),
                     utf_frame('{"battery": {"percent": -5}}'), utf_frame('{"wind": 3}'), utf_frame("x" * 65535),
                     struct.pack(">H", 2) + b"\xff\xfe"]
        time.sleep(0.5)
        refused = [d for kind, d in link.take_events() if kind == "malformed_input"]
        assert len(refused) == 6, refused
        assert link.telemetry().battery_percent == 77.0 and time.monotonic() - link.last_heard_s() < 0.3
        before = time.monotonic()
        link.return_home()
        time.sleep(0.3)
        assert app.missions(before)[:2] == [{"mission": 3}, {"mission": 1, "altitude": 60.0, "way_point_num": 1,
                                                            "0Lat": 47.3978, "0Lng": 8.5457}]
    finally:
        app.stop.set()
        link.disconnect()


def fake_autopilot(port: int):
    from pymavlink import mavutil

    return mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)


def _send_good(ap):
    ap.mav.heartbeat_send(2, 12, 128 | 1, 6 << 16, 4)
    ap.mav.local_position_ned_send(0, 10.0, 20.0, -60.0, 1.0, 0.0, 0.0)
    ap.mav.attitude_send(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_mavlink_link_refuses_bad_values_and_garbage_bytes():
    port = free_port(socket.SOCK_DGRAM)
    ap = fake_autopilot(port)
    link = MavlinkLink(f"udp://127.0.0.1:{port}")
    threading.Thread(target=lambda: [(_send_good(ap), time.sleep(0.05)) for _ in range(20)], daemon=True).start()
    link.connect(5.0)
    try:
        time.sleep(0.3)
        t = link.telemetry()
        assert (t.x_m, t.y_m, t.altitude_m, t.mode, t.armed) == (20.0, 10.0, 60.0, "velocity", True)
        assert (round(t.yaw_rad, 9), round(t.forward_mps, 9), round(t.right_mps, 9)) == (round(math.pi / 2, 9),
                                                                                         1.0, 0.0)
        link.take_events()
        ap.mav.attitude_send(0, float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0)
        ap.mav.local_position_ned_send(0, float("inf"), 0.0, -60.0, 0.0, 0.0, 0.0)
        ap.mav.local_position_ned_send(0, 1e12, 0.0, -60.0, 0.0, 0.0, 0.0)
        time.sleep(0.3)
        refused = [d for kind, d in link.take_events() if kind == "malformed_input"]
        assert len(refused) >= 2 and all(math.isfinite(v) for v in (link.telemetry().x_m, link.telemetry().y_m))
        sock = ap.port  # from the autopilot's own address: the link reads nothing from others

        @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
        @given(st.binary(min_size=1, max_size=300))
        def garbage(data):
            sock.sendto(data, ("127.0.0.1", port))

        garbage()
        sock.sendto(b"\xfd" + b"\xff" * 280, ("127.0.0.1", port))
        _send_good(ap)
        time.sleep(0.3)
        assert any(kind == "malformed_input" for kind, _ in link.take_events())
        t = link.telemetry()
        assert (t.x_m, t.y_m) == (20.0, 10.0) and time.monotonic() - link.last_heard_s() < 0.5
    finally:
        link.disconnect()
        ap.close()


def test_dji_telemetry_only_from_the_app_and_unknown_fields_ignored_once():
    station_port = free_port()
    commands = socket.create_server(("127.0.0.1", 0))  # the app's mission port
    link = DjiAppLink("127.0.0.1", commands.getsockname()[1], telemetry_port=station_port)  # home: first fix
    connecting = threading.Thread(target=link.connect, args=(10.0,), daemon=True)
    connecting.start()
    command_conn, _ = commands.accept()
    try:
        # a squatter on another address connects first, sends its GPS and holds on
        time.sleep(0.2)
        squatter = socket.create_connection(("127.0.0.1", station_port), source_address=("127.0.0.2", 0))
        squatter.sendall(utf_frame(json.dumps({"GPS": {"lat": 40.0, "lon": 8.0, "altitude": 60.0, "yaw": 0.0}})))
        time.sleep(0.3)
        assert link.telemetry() is None
        app = socket.create_connection(("127.0.0.1", station_port))
        gps = {"GPS": {"lat": 47.3978, "lon": 8.5457, "altitude": 60.0, "yaw": 90.0, "hdop": 0.8},
               "flightMode": "GPS"}
        for _ in range(3):
            app.sendall(utf_frame(json.dumps(gps)))
            time.sleep(0.1)
        connecting.join(5.0)
        t = link.telemetry()
        assert (t.lat_deg, t.x_m, t.y_m) == (47.3978, 0.0, 0.0)  # home is the app's first fix, not the squatter's
        events = [d for kind, d in link.take_events() if kind == "malformed_input"]
        assert events == [f"{link.name}: refused a telemetry connection from 127.0.0.2 (the app is 127.0.0.1)",
                          f"{link.name}: ignoring app telemetry field(s) this protocol does not know: "
                          "GPS.hdop, flightMode (reported once)"]
        squatter.close()
        app.close()
    finally:
        link.disconnect()
        command_conn.close()
        commands.close()
