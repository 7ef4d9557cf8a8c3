"""The sim link: flies ``uavpatrol simulate serve`` over our TCP protocol (:mod:`.simproto`).

One TCP connection carries JPEG frames and telemetry from the simulator and commands to
it. A reader thread decodes what arrives (a refused packet is reported as
``malformed_input`` and skipped; a stream that loses sync, a closed socket or silence are
``link_lost``) and reconnects every :data:`RECONNECT_DELAY_S` seconds until it succeeds
(``reconnected``).
"""

from __future__ import annotations

import socket
import threading
import time

import cv2
import numpy as np

from uavpatrol.link.base import DroneLink, LinkError
from uavpatrol.link.framing import FramingError, PacketDecoder
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.simproto import (
    FramePacket, Hello, VelocityCommand, decode_server_packet, encode_action, encode_command,
)
from uavpatrol.messages import Telemetry

DEFAULT_PORT = 5760
RECONNECT_DELAY_S = 0.5


class SimLink(DroneLink):
    """Client of the simulator server at ``host:port``."""

    name = "sim"

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT):
        super().__init__()
        self.host, self.port = host, port
        self.name = f"sim:{host}:{port}"
        self.home: GeoOrigin | None = None
        self._sock: socket.socket | None = None
        self._send_lock = threading.Lock()
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None

    def _open_socket(self, timeout_s: float) -> tuple[socket.socket, PacketDecoder, list]:
        """Connect and read the hello; returns the socket, its decoder and packets already read."""
        sock = socket.create_connection((self.host, self.port), timeout=timeout_s)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        decoder = PacketDecoder()
        deadline = time.monotonic() + timeout_s
        try:
            while True:
                sock.settimeout(max(0.01, deadline - time.monotonic()))
                data = sock.recv(65536)
                if not data:
                    raise LinkError(f"simulator at {self.host}:{self.port} closed the connection before its hello")
                packets = decoder.feed(data)
                if packets:
                    hello = decode_server_packet(*packets[0], time.monotonic())
                    if not isinstance(hello, Hello):
                        raise LinkError(f"simulator at {self.host}:{self.port} did not start with a hello")
                    self.home = GeoOrigin(hello.home_lat_deg, hello.home_lon_deg)
                    sock.settimeout(1.0)
                    return sock, decoder, packets[1:]
        except (OSError, FramingError, LinkError):
            sock.close()
            raise

    def connect(self, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                sock, decoder, pending = self._open_socket(max(0.1, deadline - time.monotonic()))
                break
            except (OSError, FramingError, LinkError) as exc:
                if time.monotonic() >= deadline:
                    raise LinkError(f"cannot reach the simulator at {self.host}:{self.port} ({exc}); "
                                    f"start it with `uavpatrol simulate serve --port {self.port}`") from exc
                time.sleep(0.1)
        self._sock = sock
        self._closing.clear()
        self._thread = threading.Thread(target=self._run, args=(sock, decoder, pending), name=self.name,
                                        daemon=True)
        self._thread.start()

    def _run(self, sock: socket.socket, decoder: PacketDecoder, pending: list) -> None:
        while not self._closing.is_set():
            self._read_until_lost(sock, decoder, pending)
            if self._closing.is_set():
                return
            sock, decoder, pending = self._reconnect()
            if sock is None:
                return

    def _read_until_lost(self, sock: socket.socket, decoder: PacketDecoder, pending: list) -> None:
        for packet in pending:
            self._handle(*packet)
        while not self._closing.is_set():
            try:
                data = sock.recv(1 << 20)
            except socket.timeout:
                self._report("link_lost", f"{self.name}: no data for 1 s")
                break
            except OSError as exc:
                if not self._closing.is_set():
                    self._report("link_lost", f"{self.name}: {exc}")
                break
            if not data:
                self._report("link_lost", f"{self.name}: the simulator closed the connection")
                break
            try:
                packets = decoder.feed(data)
            except FramingError as exc:
                self._report("link_lost", f"{self.name}: stream out of sync ({exc})")
                break
            for packet in packets:
                self._handle(*packet)
        with self._send_lock:
            self._sock = None
        sock.close()

    def _reconnect(self):
        while not self._closing.wait(RECONNECT_DELAY_S):
            try:
                sock, decoder, pending = self._open_socket(1.0)
            except (OSError, FramingError, LinkError):
                continue
            with self._send_lock:
                self._sock = sock
            self._restart_clock()
            self._report("reconnected", f"{self.name}: connected again")
            return sock, decoder, pending
        return None, None, None

    def _handle(self, head: bytes, payload: bytes) -> None:
        try:
            item = decode_server_packet(head, payload, time.monotonic())
        except FramingError as exc:
            self._report("malformed_input", f"{self.name}: {exc}")
            return
        if isinstance(item, Telemetry):
            self._store_telemetry(item)
        elif isinstance(item, FramePacket):
            image = cv2.imdecode(np.frombuffer(item.jpeg, np.uint8), cv2.IMREAD_COLOR)
            if image is None:
                self._report("malformed_input", f"{self.name}: frame {item.index} is not a decodable JPEG")
                return
            self._store_frame(image, item.sim_time_s)

    def _send(self, packet: bytes) -> None:
        with self._send_lock:
            if self._sock is None:
                return
            try:
                self._sock.sendall(packet)
            except OSError:
                # the reader notices the shutdown, reports link_lost and reconnects
                try:
                    self._sock.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass

    def send_velocity(self, forward_mps, right_mps, yaw_rate_rps, up_mps=0.0) -> None:
        try:
            packet = encode_command(VelocityCommand(float(forward_mps), float(right_mps), float(yaw_rate_rps),
                                                    float(up_mps)))
        except FramingError as exc:
            self._report("malformed_input", f"{self.name}: command not sent ({exc}); holding")
            packet = encode_command(VelocityCommand(0.0, 0.0, 0.0, 0.0))
        self._send(packet)

    def return_home(self) -> None:
        self._send(encode_action("return"))

    def land(self) -> None:
        self._send(encode_action("land"))

    def disconnect(self) -> None:
        if self._closing.is_set():
            return
        self.hold()
        self._closing.set()
        with self._send_lock:
            sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()
        if self._thread is not None:
            self._thread.join(2.0)
