"""The drone side of our sim protocol (:mod:`uavpatrol.link.simproto`): a TCP server that
sends each client a hello, then frames and telemetry every step, and takes its commands.

Every client may command (the last command wins; the vehicle enters its velocity mode on
the first one, as a DJI app does with the virtual stick). A client whose socket cannot take
a step's packets within :data:`SEND_TIMEOUT_S` is dropped; a malformed packet is counted
in :attr:`SimProtocolServer.refused` and skipped, a stream out of sync closes that client.
"""

from __future__ import annotations

import socket
import threading

from uavpatrol.link.vehicle import DroneSnapshot, Vehicle
from uavpatrol.link.framing import FramingError, PacketDecoder
from uavpatrol.link import simproto as sp

SEND_TIMEOUT_S = 0.5
MAX_CLIENT_PACKET_BYTES = 64 * 1024


class SimProtocolServer:
    def __init__(self, vehicle: Vehicle, host: str, port: int, rate_hz: float):
        self.vehicle, self.rate_hz = vehicle, rate_hz
        self._server = socket.create_server((host, port))
        self._server.settimeout(0.2)
        self._clients: list[socket.socket] = []
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._accept_loop, name="sim protocol", daemon=True)
        self.refused = 0

    @property
    def port(self) -> int:
        return self._server.getsockname()[1]

    def start(self) -> "SimProtocolServer":
        self._thread.start()
        return self

    def close(self) -> None:
        self._closing.set()
        self._server.close()
        with self._lock:
            clients, self._clients = self._clients, []
        for client in clients:
            _close(client)
        self._thread.join(2.0)

    def _accept_loop(self) -> None:
        while not self._closing.is_set():
            try:
                conn, _ = self._server.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.settimeout(SEND_TIMEOUT_S)
            home = getattr(self.vehicle, "home", None)
            try:
                conn.sendall(sp.encode_hello(self.rate_hz, home.lat_deg if home else 0.0, home.lon_deg if home else 0.0))
            except OSError:
                _close(conn)
                continue
            with self._lock:
                self._clients.append(conn)
            threading.Thread(target=self._read_client, args=(conn,), name="sim client", daemon=True).start()

    def _read_client(self, conn: socket.socket) -> None:
        decoder = PacketDecoder(MAX_CLIENT_PACKET_BYTES)
        while not self._closing.is_set():
            try:
                data = conn.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                break
            try:
                packets = decoder.feed(data)
            except FramingError:
                self.refused += 1
                break
            for head, payload in packets:
                try:
                    item = sp.decode_client_packet(head, payload)
                except FramingError:
                    self.refused += 1
                    continue
                if isinstance(item, sp.VelocityCommand):
                    if self.vehicle.snapshot().mode != "velocity":
                        self.vehicle.request_mode("velocity")
                    self.vehicle.set_velocity(item.forward_mps, item.right_mps, item.yaw_rate_rps, item.up_mps)
                else:
                    self.vehicle.request_mode(item)
        self._drop(conn)

    def _drop(self, conn: socket.socket) -> None:
        with self._lock:
            if conn in self._clients:
                self._clients.remove(conn)
        _close(conn)

    def broadcast(self, s: DroneSnapshot, index: int, jpeg: bytes) -> None:
        """Send one step (frame, then telemetry) to every client."""
        packet = sp.encode_frame(index, s.time_s, jpeg) + sp.encode_telemetry({
            "sim_time_s": s.time_s, "x_m": s.x_m, "y_m": s.y_m, "altitude_m": s.altitude_m, "yaw_rad": s.yaw_rad,
            "roll_rad": s.roll_rad, "pitch_rad": s.pitch_rad, "forward_mps": s.forward_mps,
            "right_mps": s.right_mps, "up_mps": s.up_mps, "lat_deg": s.lat_deg, "lon_deg": s.lon_deg,
            "battery_percent": s.battery_percent, "battery_voltage_v": s.battery_voltage_v,
            "mode": s.mode, "armed": s.armed})
        with self._lock:
            clients = list(self._clients)
        for client in clients:
            try:
                client.sendall(packet)
            except OSError:
                self._drop(client)


def _close(conn: socket.socket) -> None:
    try:
        conn.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    conn.close()
