"""The app side of the DJI-app protocol: makes a :class:`~uavpatrol.link.vehicle.Vehicle`
behave like the authors' Android app in front of a DJI aircraft.

It listens on ``app_port`` (6665) for the station's mission messages; once a station has
connected, it connects back to that station's host on ``station_port`` (6666) and sends its
telemetry every ``telemetry_period_s`` (the authors' app: 2 s; the simulator default
0.1 s). Missions: 0 take off (DJI's auto take-off climbs to 1.2 m), 2 virtual stick
(velocity mode, body frame, scaled as :mod:`uavpatrol.link.djiproto` says), 3 virtual
stick off (hover), 1 waypoints — flown only when the last waypoint is home (within
:data:`HOME_WAYPOINT_M`), as a return; other waypoint missions are refused. A malformed
message is counted in :attr:`DjiAppEndpoint.refused` and skipped.
"""

from __future__ import annotations

import socket
import threading

from uavpatrol.geometry.conventions import body_to_world_velocity
from uavpatrol.link import djiproto as dj
from uavpatrol.link.vehicle import Vehicle
from uavpatrol.link.framing import FramingError, decode_utf_body, encode_json_utf
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.utf_stream import receive_utf_frames

DJI_TAKEOFF_ALTITUDE_M = 1.2
HOME_WAYPOINT_M = 10.0


class DjiAppEndpoint:
    """Plays the app for ``vehicle``; ``home`` is the geodetic point of local (0, 0)."""

    def __init__(self, vehicle: Vehicle, home: GeoOrigin, host: str = "127.0.0.1",
                 app_port: int = dj.APP_COMMAND_PORT, station_port: int = dj.STATION_TELEMETRY_PORT,
                 telemetry_period_s: float = 0.1):
        if not 0.01 <= telemetry_period_s <= 10.0:
            raise ValueError(f"telemetry period {telemetry_period_s} s must lie in [0.01, 10]")
        self.vehicle, self.home = vehicle, home
        self.station_port, self.telemetry_period_s = station_port, telemetry_period_s
        self._server = socket.create_server((host, app_port))
        self._server.settimeout(0.2)
        self._closing = threading.Event()
        self._station_host: str | None = None
        self._host_changed = threading.Event()
        self._threads = [threading.Thread(target=t, name=f"dji app {n}", daemon=True)
                         for n, t in (("missions", self._accept_loop), ("telemetry", self._telemetry_loop))]
        self.refused = 0
        self.missions: list[int] = []
        """Mission numbers received, in order (for tests and logs)."""

    @property
    def app_port(self) -> int:
        return self._server.getsockname()[1]

    def start(self) -> "DjiAppEndpoint":
        for thread in self._threads:
            thread.start()
        return self

    def close(self) -> None:
        self._closing.set()
        self._server.close()
        for thread in self._threads:
            thread.join(2.0)

    # --- missions in ----------------------------------------------------------------------------------
    def _accept_loop(self) -> None:
        while not self._closing.is_set():
            try:
                conn, (peer_host, _) = self._server.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            self._station_host = peer_host
            self._host_changed.set()
            self._serve(conn)

    def _serve(self, conn: socket.socket) -> None:
        receive_utf_frames(conn, self._closing, self._station_frame)

    def _station_frame(self, body: bytes) -> None:
        try:
            self._mission(dj.decode_station_message(decode_utf_body(body)))
        except FramingError:
            self.refused += 1

    def _mission(self, message: dj.StationMessage) -> None:
        self.missions.append(message.mission)
        if message.mission == dj.MISSION_STICK:
            if self.vehicle.snapshot().mode != "velocity":
                self.vehicle.request_mode("velocity")
            self.vehicle.set_velocity(*message.body_command())
        elif message.mission == dj.MISSION_STICK_OFF:
            self.vehicle.request_mode("hold")
        elif message.mission == dj.MISSION_TAKEOFF:
            self.vehicle.arm(True)
            self.vehicle.takeoff(max(DJI_TAKEOFF_ALTITUDE_M, self.vehicle.snapshot().altitude_m))
        else:
            lat, lon = message.points_deg[-1]
            east, north = self.home.to_enu(lat, lon)
            if (east * east + north * north) ** 0.5 <= HOME_WAYPOINT_M:
                self.vehicle.request_mode("return")
            else:
                self.refused += 1

    # --- telemetry out -----------------------------------------------------------------------------------
    def _telemetry_loop(self) -> None:
        while not self._closing.is_set():
            if not self._host_changed.wait(0.2):
                continue
            self._host_changed.clear()
            try:
                sock = socket.create_connection((self._station_host, self.station_port), timeout=1.0)
            except OSError:
                self._host_changed.set()
                self._closing.wait(0.5)
                continue
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with sock:
                while not self._closing.is_set() and not self._host_changed.is_set():
                    s = self.vehicle.snapshot()
                    east, north = body_to_world_velocity(s.forward_mps, s.right_mps, s.yaw_rad)
                    message = dj.app_telemetry(s.lat_deg, s.lon_deg, s.altitude_m, s.yaw_rad, north, east,
                                               -s.up_mps, s.battery_percent, s.battery_voltage_v)
                    try:
                        sock.sendall(encode_json_utf(message))
                    except OSError:
                        self._host_changed.set()
                        break
                    self._closing.wait(self.telemetry_period_s)
