"""DJI link: the authors' Android-app protocol (:mod:`uavpatrol.link.djiproto`), station side
(the app's side, as the simulator plays it: :mod:`uavpatrol.link.djiapp_vehicle`).

``djiapp:HOST:PORT`` connects to the app's command server at HOST:PORT (6665) and listens
on ``telemetry_port`` (6666) for the app's own connection carrying its telemetry. A
streamer thread sends the virtual stick every 100 ms (DJI expects 5-25 Hz and stops the
aircraft when the stream stops); a stick older than :data:`STICK_MAX_AGE_S` is sent as
zero. The app sends its camera separately: ``video_url`` (RTSP, HTTP MJPEG, ...).

The protocol has no return or land mission, so :meth:`DjiAppLink.return_home` sends a
one-waypoint mission (mission 1) to the first GPS fix at the current altitude, and
:meth:`DjiAppLink.land` streams a 1 m/s descent (throttle -0.5); DJI's own low-altitude
protection lands the aircraft at the end. Telemetry arrives about every 2 s from the
authors' app, so :attr:`expected_telemetry_period_s` is 2 s (video frames do not count as
hearing from the aircraft: only its telemetry tells where it is).

The telemetry port takes connections only from the app's own address (the address the
command connection reaches): any other peer is closed at once and reported once, so no
one else on the network can feed the runtime positions (or a home point). Telemetry
fields this protocol does not know are ignored and reported once each.
"""

from __future__ import annotations

import math
import socket
import threading
import time

from uavpatrol.link import djiproto as dj
from uavpatrol.link.base import DroneLink, LinkError
from uavpatrol.link.framing import FramingError, decode_utf_body, encode_json_utf
from uavpatrol.link.utf_stream import receive_utf_frames
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.video import VideoSource

STICK_PERIOD_S = 0.1
STICK_MAX_AGE_S = 0.3
LAND_DESCENT_MPS = 1.0
RECONNECT_DELAY_S = 0.5


class DjiAppLink(DroneLink):
    """Station side of the DJI-app protocol. ``geo_origin``: the point local ENU (0, 0) stands
    for (default: the first GPS fix)."""

    expected_telemetry_period_s = 2.0
    max_yaw_rate_rps = math.radians(dj.STICK_YAW_DPS)  # the app's full yaw stick

    def __init__(self, host: str, port: int = dj.APP_COMMAND_PORT, telemetry_port: int = dj.STATION_TELEMETRY_PORT,
                 video_url: str | None = None, geo_origin: GeoOrigin | None = None,
                 telemetry_host: str = "0.0.0.0"):
        super().__init__()
        self.host, self.port = host, port
        self.name = f"djiapp:{host}:{port}"
        self._telemetry_addr = (telemetry_host, telemetry_port)
        self._video_url = video_url
        self._video: VideoSource | None = None
        self._geo_origin = geo_origin
        self._home_fix: tuple[float, float] | None = None
        self._app_state = dj.AppState()
        self._cmd_sock: socket.socket | None = None
        self._listener: socket.socket | None = None
        self._send_lock = threading.Lock()
        self._closing = threading.Event()
        self._threads: list[threading.Thread] = []
        self._stick = dj.virtual_stick(0.0, 0.0, 0.0)
        self._stick_time_s = 0.0
        self._streaming = False
        self._landing = False
        self._app_ips: set[str] = set()
        self._refused_peers: set[str] = set()
        self._ignored_fields: set[str] = set()

    @property
    def telemetry_port(self) -> int:
        """The port actually listened on (useful when 0 was asked for)."""
        return self._listener.getsockname()[1] if self._listener else self._telemetry_addr[1]

    # --- lifecycle ------------------------------------------------------------------------------------
    def connect(self, timeout_s: float = 10.0) -> None:
        try:
            self._app_ips = {info[4][0] for info in socket.getaddrinfo(self.host, self.port, type=socket.SOCK_STREAM)}
        except OSError as exc:
            raise LinkError(f"cannot resolve the DJI app's address {self.host!r} ({exc}); give its IP address") from exc
        try:
            self._listener = socket.create_server(self._telemetry_addr, reuse_port=False)
        except OSError as exc:
            raise LinkError(f"cannot listen for the DJI app's telemetry on port {self._telemetry_addr[1]}: {exc}; "
                            f"free the port or choose another with --dji-telemetry-port") from exc
        self._listener.settimeout(0.2)
        self._start(self._accept_telemetry, "telemetry")
        deadline = time.monotonic() + timeout_s
        while self._cmd_sock is None:
            try:
                self._open_command_socket(max(0.1, deadline - time.monotonic()))
            except OSError as exc:
                if time.monotonic() >= deadline:
                    self.disconnect()
                    raise LinkError(f"cannot reach the DJI app at {self.host}:{self.port} ({exc}); is the app "
                                    f"running and the phone on this network?") from exc
                time.sleep(0.1)
        self._start(self._stream_stick, "stick")
        self._start(self._watch_command_socket, "commands")
        if self._video_url:
            self._video = VideoSource(self._video_url, self._store_frame,
                                      lambda detail: self._report("stale_frame", detail)).start()
        while self.telemetry() is None:
            if time.monotonic() >= deadline:
                self.disconnect()
                raise LinkError(f"the DJI app at {self.host}:{self.port} sent no GPS telemetry to port "
                                f"{self.telemetry_port} within {timeout_s:.0f} s")
            time.sleep(0.02)

    def _start(self, target, what: str) -> None:
        thread = threading.Thread(target=target, name=f"{self.name} {what}", daemon=True)
        thread.start()
        self._threads.append(thread)

    def _open_command_socket(self, timeout_s: float) -> None:
        sock = socket.create_connection((self.host, self.port), timeout=timeout_s)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(0.5)
        with self._send_lock:
            self._cmd_sock = sock

    def disconnect(self) -> None:
        if self._closing.is_set():
            return
        self._send_message(dj.virtual_stick(0.0, 0.0, 0.0))
        self._closing.set()
        for thread in self._threads:
            thread.join(2.0)
        if self._video is not None:
            self._video.stop()
        with self._send_lock:
            for sock in (self._cmd_sock, self._listener):
                if sock is not None:
                    sock.close()
            self._cmd_sock = None

    # --- sending --------------------------------------------------------------------------------------
    def _send_message(self, message: dict) -> None:
        frame = encode_json_utf(message)
        with self._send_lock:
            if self._cmd_sock is None:
                return
            try:
                self._cmd_sock.sendall(frame)
            except OSError as exc:
                self._report("link_lost", f"{self.name}: {exc}")
                self._cmd_sock.close()
                self._cmd_sock = None

    def send_velocity(self, forward_mps, right_mps, yaw_rate_rps, up_mps=0.0) -> None:
        stick = dj.virtual_stick(forward_mps, right_mps, yaw_rate_rps, up_mps)
        with self._lock:
            self._stick, self._stick_time_s, self._streaming, self._landing = stick, time.monotonic(), True, False
        self._send_message(stick)

    def arm_and_takeoff(self, altitude_m: float, timeout_s: float = 30.0) -> None:
        """Mission 0 (take off) unless already flying, then climb on the virtual stick to ``altitude_m``."""
        deadline = time.monotonic() + timeout_s
        if self.telemetry().altitude_m < 1.0:
            self._send_message(dj.takeoff())
        while self.telemetry().altitude_m < 0.95 * altitude_m:
            if time.monotonic() > deadline:
                raise LinkError(f"{self.name}: did not reach {altitude_m:.0f} m within {timeout_s:.0f} s")
            self.send_velocity(0.0, 0.0, 0.0, dj.STICK_THROTTLE_MPS)
            time.sleep(STICK_PERIOD_S)
        self.hold()

    def return_home(self) -> None:
        with self._lock:
            self._streaming = False
            home, telemetry = self._home_fix, self._telemetry
        self._send_message(dj.stick_off())
        if home is not None and telemetry is not None:
            self._send_message(dj.waypoints(max(telemetry.altitude_m, 5.0), [home]))

    def land(self) -> None:
        with self._lock:
            self._streaming, self._landing = True, True

    # --- threads -----------------------------------------------------------------------------------------
    def _stream_stick(self) -> None:
        while not self._closing.wait(STICK_PERIOD_S):
            with self._lock:
                streaming, stick, t, landing = self._streaming, self._stick, self._stick_time_s, self._landing
            if not streaming:
                continue
            if landing:
                stick = dj.virtual_stick(0.0, 0.0, 0.0, -LAND_DESCENT_MPS)
            elif time.monotonic() - t > STICK_MAX_AGE_S:
                stick = dj.virtual_stick(0.0, 0.0, 0.0)
            self._send_message(stick)

    def _watch_command_socket(self) -> None:
        """Reconnect the command connection when it drops (the app restarted)."""
        while not self._closing.wait(RECONNECT_DELAY_S):
            with self._send_lock:
                alive = self._cmd_sock is not None
            if alive:
                continue
            try:
                self._open_command_socket(1.0)
                self._report("reconnected", f"{self.name}: command connection open again")
            except OSError:
                continue

    def _accept_telemetry(self) -> None:
        while not self._closing.is_set():
            try:
                conn, peer = self._listener.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            if peer[0] not in self._app_ips:
                conn.close()
                if peer[0] not in self._refused_peers:
                    self._refused_peers.add(peer[0])
                    self._report("malformed_input", f"{self.name}: refused a telemetry connection from {peer[0]} "
                                                    f"(the app is {', '.join(sorted(self._app_ips))})")
                continue
            self._read_telemetry(conn)

    def _read_telemetry(self, conn: socket.socket) -> None:
        why = receive_utf_frames(conn, self._closing, self._handle)
        if why:
            self._report("link_lost", f"{self.name}: the app's telemetry connection {why}")

    def _handle(self, body: bytes) -> None:
        try:
            state, ignored = dj.update_app_state(self._app_state, decode_utf_body(body))
            if state.gps is not None and self._geo_origin is None:
                self._geo_origin = GeoOrigin(state.gps["lat"], state.gps["lon"])
            telemetry = dj.telemetry_from_app(state, self._geo_origin, time.monotonic(), mode="virtual_stick") \
                if state.gps is not None else None
        except (FramingError, ValueError) as exc:
            self._report("malformed_input", f"{self.name}: app telemetry refused ({exc})")
            return
        self._app_state = state
        new = sorted(set(ignored) - self._ignored_fields)
        if new:
            self._ignored_fields.update(new)
            self._report("malformed_input", f"{self.name}: ignoring app telemetry field(s) this protocol does not know: "
                                            f"{', '.join(new)[:500]} (reported once)")
        if telemetry is None:
            return
        with self._lock:
            if self._home_fix is None:
                self._home_fix = (state.gps["lat"], state.gps["lon"])
        self._store_telemetry(telemetry)
