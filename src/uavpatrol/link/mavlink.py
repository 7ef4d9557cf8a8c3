"""MAVLink link (pymavlink) to a PX4 or ArduPilot autopilot, or to the simulator server.

``mavlink:udp://HOST:PORT`` listens on HOST:PORT for the autopilot (PX4 SITL and most
companion setups send to 14540; we answer to the sender), ``udpout://HOST:PORT`` sends
first, ``tcp://HOST:PORT`` connects, and a serial device is ``/dev/ttyACM0:57600``.

The link talks to one autopilot: the system of the first PX4 / ArduPilot heartbeat. On a
UDP listen address it then reads and answers only that heartbeat's sender address (any
other sender is ignored and reported once), and on every wire it drops messages of other
system ids. Every decoded field is range-checked (:func:`mavproto.checked_state`) before
it is stored: a message with one bad value is refused whole.

Threads: a reader decodes everything the autopilot sends (HEARTBEAT, LOCAL_POSITION_NED,
GLOBAL_POSITION_INT, ATTITUDE, SYS_STATUS, BATTERY_STATUS, COMMAND_ACK, STATUSTEXT) into
telemetry; a heartbeat thread sends our HEARTBEAT at 1 Hz as system :data:`GCS_SYSTEM_ID`
(not 255, QGroundControl's, so ArduPilot's ``SYSID_MYGCS`` can name this program); a
setpoint streamer re-sends the latest body-frame velocity setpoint at
:data:`SETPOINT_RATE_HZ` (PX4 leaves OFFBOARD when setpoints stop for about 0.5 s) — a
setpoint older than :data:`SETPOINT_MAX_AGE_S` is streamed as zero velocity, so a stuck
runtime brakes the drone rather than flying blind.

STATUSTEXT warnings and errors (severity 0-4) are reported as ``autopilot_text`` events,
and the latest ones name the reason when the autopilot refuses to arm or take off. Return
home and landing are re-sent until the autopilot's heartbeat shows the mode (UDP loses
packets), in a thread that :meth:`MavlinkLink.disconnect` waits for.

Video comes from a separate stream (``video_url``, :mod:`uavpatrol.link.video`).
"""

from __future__ import annotations

import collections
import errno
import os
import socket
import struct
import threading
import time

from uavpatrol.geometry.conventions import world_to_body_velocity
from uavpatrol.link import mavproto as mp
from uavpatrol.link.base import DroneLink, LinkError
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.video import VideoSource
from uavpatrol.messages import MessageError, Telemetry

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set before the import)

SETPOINT_RATE_HZ = 20.0
SETPOINT_MAX_AGE_S = 0.3
HEARTBEAT_PERIOD_S = 1.0
TELEMETRY_RATE_HZ = 10.0
GCS_SYSTEM_ID = 245
"""Our MAVLink system id (MAVSDK's ground-station default; QGroundControl is 255)."""
GCS_COMPONENT_ID = 191
"""MAV_COMP_ID_ONBOARD_COMPUTER."""
ARM_RETRY_S = 1.0
"""Pause [s] between arming attempts the autopilot refused (pre-arm checks still failing)."""
TAKEOFF_REACHED_M = 0.1
"""The take-off counts as done within this distance [m] below the asked altitude."""
CLIMB_SETTLED_S = 2.0
"""... or once the climb has stopped (|vertical speed| < 0.1 m/s) this long [s] above 90 %."""
HANDOVER_TIMEOUT_S = 10.0
"""How long [s] return home / landing are re-sent until the heartbeat shows the mode."""
STATUSTEXT_KEPT = 20
_MAV = mavutil.mavlink


class AutopilotUdp(mavutil.mavudp):
    """pymavlink's UDP listener, locked to one peer by :meth:`lock`: before, it answers
    every sender (pymavlink's way); after, datagrams from any other address are dropped
    unread and counted in :attr:`foreign`, and only the peer is written to."""

    def __init__(self, address: str, **kwargs):
        super().__init__(address, input=True, **kwargs)
        self.peer: tuple[str, int] | None = None
        self.last_sender: tuple[str, int] | None = None
        self.foreign: dict[tuple[str, int], int] = {}

    def lock(self, peer: tuple[str, int]) -> None:
        self.peer = peer
        self.clients = {peer}
        self.clients_last_alive = {peer: time.time()}

    def recv(self, n=None):
        try:
            data, sender = self.port.recvfrom(mavutil.UDP_MAX_PACKET_LEN)
        except socket.error as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED):
                return ""
            raise
        if self.peer is not None and sender != self.peer:
            self.foreign[sender] = self.foreign.get(sender, 0) + 1
            return ""
        self.last_sender = sender
        if self.peer is None:
            self.clients.add(sender)
            self.clients_last_alive[sender] = time.time()
        return data


def pymavlink_device(url: str) -> str:
    """The pymavlink connection string of a ``--link mavlink:URL`` address.

    ValueError naming the accepted forms for anything else.
    """
    for prefix, device in (("udp://", "udpin:"), ("udpin://", "udpin:"), ("udpout://", "udpout:"),
                           ("tcp://", "tcp:")):
        if url.startswith(prefix):
            rest = url[len(prefix):]
            host, _, port = rest.rpartition(":")
            if not host or not port.isdigit():
                break
            return f"{device}{host}:{port}"
    else:
        if url.startswith("/dev/"):
            return url.replace(":", ",", 1) if ":" in url else url
    raise ValueError(f"MAVLink address {url!r} not understood; use udp://HOST:PORT (listen), "
                     f"udpout://HOST:PORT, tcp://HOST:PORT or /dev/ttyXXX:BAUD")


class MavlinkLink(DroneLink):
    """One autopilot over MAVLink; ``geo_origin`` only matters when the autopilot sends no
    LOCAL_POSITION_NED (positions then come from GPS relative to it, or to the first fix);
    ``system_id``: ours on the wire (1-254)."""

    def __init__(self, url: str, video_url: str | None = None, geo_origin: GeoOrigin | None = None,
                 system_id: int = GCS_SYSTEM_ID):
        super().__init__()
        if not 1 <= system_id <= 254:
            raise ValueError(f"MAVLink system id {system_id} must lie in [1, 254] (255 is QGroundControl's)")
        self.system_id = system_id
        self.url = url
        self.name = f"mavlink:{url}"
        self._device = pymavlink_device(url)
        self._video_url = video_url
        self._video: VideoSource | None = None
        self._conn = None
        self._send_lock = threading.Lock()
        self._closing = threading.Event()
        self._threads: list[threading.Thread] = []
        self.autopilot: str | None = None
        self._target = (1, 1)
        self._geo_origin = geo_origin
        self._state: dict = {}
        self._setpoint = mp.setpoint_from_body(0.0, 0.0, 0.0)
        self._setpoint_time_s = 0.0
        self._streaming = False
        self._acks: dict[int, int] = {}
        self._ack_event = threading.Condition()
        self._texts: collections.deque[tuple[float, int, str]] = collections.deque(maxlen=STATUSTEXT_KEPT)
        self._foreign_reported: set = set()
        self._handover: threading.Thread | None = None
        self._tlog_path: str | None = None
        self._tlog = None

    def record_wire(self, path) -> bool:
        """Log every message the autopilot sends to ``path`` as a ``.tlog`` (8-byte
        big-endian microseconds since 1970, then the MAVLink packet), from :meth:`connect` on."""
        self._tlog_path = str(path)
        return True

    # --- lifecycle -------------------------------------------------------------------------------
    def connect(self, timeout_s: float = 10.0) -> None:
        try:
            if self._device.startswith("udpin:"):
                self._conn = AutopilotUdp(self._device[len("udpin:"):], source_system=self.system_id,
                                          source_component=GCS_COMPONENT_ID)
            else:
                self._conn = mavutil.mavlink_connection(self._device, source_system=self.system_id,
                                                        source_component=GCS_COMPONENT_ID, robust_parsing=True)
        except OSError as exc:
            raise LinkError(f"cannot open MAVLink {self.url}: {exc}") from exc
        if self._tlog_path is not None:
            try:
                self._tlog = open(self._tlog_path, "wb")  # closed by disconnect
            except OSError as exc:
                self._conn.close()
                raise LinkError(f"cannot write the MAVLink log {self._tlog_path}: {exc}") from exc
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self._conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if msg is not None and mp.autopilot_of(msg.autopilot) is not None:
                self.autopilot = mp.autopilot_of(msg.autopilot)
                self._target = (msg.get_srcSystem(), msg.get_srcComponent())
                if isinstance(self._conn, AutopilotUdp):
                    self._conn.lock(self._conn.last_sender)
                self._on_heartbeat(msg)
                break
        else:
            self._conn.close()
            raise LinkError(f"no PX4 / ArduPilot heartbeat on {self.url} within {timeout_s:.0f} s; is the "
                            f"autopilot (or `uavpatrol simulate serve`) sending to this address?")
        for name, target in (("reader", self._read), ("heartbeat", self._heartbeats),
                             ("setpoints", self._stream_setpoints)):
            thread = threading.Thread(target=target, name=f"{self.name} {name}", daemon=True)
            thread.start()
            self._threads.append(thread)
        for msg_id in (_MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, _MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                       _MAV.MAVLINK_MSG_ID_ATTITUDE, _MAV.MAVLINK_MSG_ID_SYS_STATUS):
            self._command(_MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / TELEMETRY_RATE_HZ)
        if self._video_url:
            self._video = VideoSource(self._video_url, self._store_frame,
                                      lambda detail: self._report("stale_frame", detail)).start()

    def disconnect(self) -> None:
        """Hold (unless the drone was handed to its return / landing: then wait until the
        autopilot confirmed it), stop the threads and close the wire."""
        if self._conn is None or self._closing.is_set():
            return
        if self._handover is not None:
            self._handover.join(HANDOVER_TIMEOUT_S + 1.0)
        else:
            self.hold()
            time.sleep(2.0 / SETPOINT_RATE_HZ)
        self._closing.set()
        for thread in self._threads:
            thread.join(2.0)
        if self._video is not None:
            self._video.stop()
        self._conn.close()
        if self._tlog is not None:
            self._tlog.close()

    # --- sending ---------------------------------------------------------------------------------------
    def _send(self, fn_name: str, *args) -> None:
        with self._send_lock:
            try:
                getattr(self._conn.mav, fn_name)(*args)
            except OSError as exc:
                self._report("link_lost", f"{self.name}: send failed ({exc})")

    def _command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self._send("command_long_send", *self._target, command, 0, *p)

    def _command_acked(self, command: int, *params: float, timeout_s: float = 5.0) -> bool:
        """Send COMMAND_LONG until its COMMAND_ACK arrives (re-sent every 0.5 s: UDP loses
        packets); True when accepted, False when refused or never answered."""
        deadline = time.monotonic() + max(0.1, timeout_s)
        with self._ack_event:
            self._acks.pop(command, None)
        while time.monotonic() < deadline:
            self._command(command, *params)
            with self._ack_event:
                if self._ack_event.wait_for(lambda: command in self._acks, min(0.5, deadline - time.monotonic())):
                    return self._acks[command] == _MAV.MAV_RESULT_ACCEPTED
        return False

    def _send_setpoint(self, sp: mp.BodySetpoint) -> None:
        ms = int(time.monotonic() * 1000) & 0xFFFFFFFF
        self._send("set_position_target_local_ned_send", ms, *self._target, sp.coordinate_frame, sp.type_mask,
                   0.0, 0.0, 0.0, sp.vx, sp.vy, sp.vz, 0.0, 0.0, 0.0, 0.0, sp.yaw_rate)

    def send_velocity(self, forward_mps, right_mps, yaw_rate_rps, up_mps=0.0) -> None:
        sp = mp.setpoint_from_body(forward_mps, right_mps, yaw_rate_rps, up_mps)
        with self._lock:
            self._setpoint, self._setpoint_time_s, self._streaming = sp, time.monotonic(), True
        self._send_setpoint(sp)

    def set_flight_mode(self, flight_mode: str) -> bool:
        """Ask the autopilot for one of :data:`~uavpatrol.link.mavproto.FLIGHT_MODES`; True if acked."""
        custom, main, sub = mp.custom_mode_for(self.autopilot, flight_mode)
        if self.autopilot == "px4":
            return self._command_acked(_MAV.MAV_CMD_DO_SET_MODE, mp.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        return self._command_acked(_MAV.MAV_CMD_DO_SET_MODE, mp.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom)

    def return_home(self) -> None:
        self._hand_over(_MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH, "return")

    def land(self) -> None:
        self._hand_over(_MAV.MAV_CMD_NAV_LAND, "land")

    def _hand_over(self, command: int, flight_mode: str) -> None:
        """Stop the setpoints and send ``command`` now, then keep re-sending it in a thread
        until the autopilot's heartbeat reports ``flight_mode`` (``link_lost`` if it never
        does within :data:`HANDOVER_TIMEOUT_S`)."""
        with self._lock:
            self._streaming = False
        self._command(command)
        thread = threading.Thread(target=self._confirm_mode, args=(command, flight_mode),
                                  name=f"{self.name} {flight_mode}", daemon=True)
        self._handover = thread
        thread.start()

    def _confirm_mode(self, command: int, flight_mode: str) -> None:
        deadline = time.monotonic() + HANDOVER_TIMEOUT_S
        while time.monotonic() < deadline:
            with self._lock:
                if self._state.get("mode") == flight_mode:
                    return
            self._command(command)
            time.sleep(0.5)
        self._report("link_lost", f"{self.name}: the autopilot did not enter {flight_mode} within "
                                  f"{HANDOVER_TIMEOUT_S:.0f} s of being told to; take over with the remote control")

    def _reason(self, since_s: float) -> str:
        """The autopilot's STATUSTEXT warnings and errors since ``since_s`` [monotonic s], joined."""
        with self._lock:
            texts = [text for t, severity, text in self._texts if t >= since_s and severity <= mp.MAV_SEVERITY_WARNING]
        return "; ".join(dict.fromkeys(texts)) or "it gave no reason (no STATUSTEXT)"

    def _arm(self, deadline_s: float) -> None:
        """Arm, retrying every :data:`ARM_RETRY_S` while the autopilot refuses (its pre-arm
        checks may pass once it has a position estimate); LinkError with its reason at the
        deadline."""
        first_try = time.monotonic()
        while True:
            attempt = time.monotonic()
            if self._command_acked(_MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=min(5.0, deadline_s - attempt)):
                return
            time.sleep(0.2)  # its STATUSTEXT may follow the refusal
            if time.monotonic() + ARM_RETRY_S > deadline_s:
                raise LinkError(f"{self.name}: the autopilot refused to arm for {time.monotonic() - first_try:.0f} s: "
                                f"{self._reason(first_try)}")
            time.sleep(ARM_RETRY_S)

    def _wait_climb(self, altitude_m: float, deadline_s: float, timeout_s: float) -> None:
        """Until the altitude is within :data:`TAKEOFF_REACHED_M` of ``altitude_m``, or the
        climb has settled above 90 % of it; LinkError at the deadline."""
        settled_since = None
        while True:
            t = self.telemetry()
            if t.altitude_m >= altitude_m - TAKEOFF_REACHED_M:
                return
            if t.altitude_m >= 0.9 * altitude_m and abs(t.up_mps) < 0.1:
                settled_since = settled_since or time.monotonic()
                if time.monotonic() - settled_since >= CLIMB_SETTLED_S:
                    return
            else:
                settled_since = None
            if time.monotonic() > deadline_s:
                raise LinkError(f"{self.name}: did not reach {altitude_m:.0f} m within {timeout_s:.0f} s (at "
                                f"{t.altitude_m:.1f} m, {t.mode or 'unknown mode'}"
                                f"{', armed' if t.armed else ', disarmed'}); {self._reason(deadline_s - timeout_s)}")
            time.sleep(0.05)

    def arm_and_takeoff(self, altitude_m: float, timeout_s: float = 30.0) -> None:
        """PX4: stream zero setpoints (OFFBOARD needs them beforehand), arm, NAV_TAKEOFF
        (AMSL altitude), climb, then OFFBOARD. ArduPilot: GUIDED, arm, NAV_TAKEOFF (relative
        altitude) with NO setpoints until the climb ends (in GUIDED a velocity setpoint ends
        the take-off: zero climb on the ground), then setpoints. Arming is retried while the
        pre-arm checks fail. A drone already armed and above 1 m only switches to the
        velocity mode. LinkError naming the step and the autopilot's reason when one fails."""
        start = time.monotonic()
        deadline = start + timeout_s
        while self.telemetry() is None:
            if time.monotonic() > deadline:
                raise LinkError(f"{self.name}: no position telemetry; cannot take off")
            time.sleep(0.05)
        flying = self.telemetry().armed and self.telemetry().altitude_m > 1.0
        if self.autopilot == "px4" or flying:
            self.hold()
        if not flying:
            if self.autopilot == "ardupilot" and not self.set_flight_mode("velocity"):
                raise LinkError(f"{self.name}: ArduPilot refused GUIDED mode: {self._reason(start)}")
            self._arm(deadline)
            with self._lock:
                amsl_offset = self._state.get("amsl_minus_relative_m", 0.0)
            target = altitude_m + amsl_offset if self.autopilot == "px4" else altitude_m
            if not self._command_acked(_MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                                       float("nan"), target):
                raise LinkError(f"{self.name}: the autopilot refused to take off: {self._reason(start)}")
            self._wait_climb(altitude_m, deadline, timeout_s)
        self.hold()
        name = "OFFBOARD" if self.autopilot == "px4" else "GUIDED"
        if not self.set_flight_mode("velocity"):
            raise LinkError(f"{self.name}: the autopilot refused the velocity mode ({name})")
        while True:  # the mode counts once the autopilot's own heartbeat reports it
            with self._lock:
                if self._state.get("mode") == "velocity":
                    break
            if time.monotonic() > deadline:
                raise LinkError(f"{self.name}: the heartbeat never reported {name}")
            self.hold()
            time.sleep(0.05)

    # --- threads ---------------------------------------------------------------------------------------
    def _heartbeats(self) -> None:
        while not self._closing.wait(HEARTBEAT_PERIOD_S):
            self._send("heartbeat_send", _MAV.MAV_TYPE_ONBOARD_CONTROLLER, _MAV.MAV_AUTOPILOT_INVALID, 0, 0,
                       _MAV.MAV_STATE_ACTIVE)

    def _stream_setpoints(self) -> None:
        period = 1.0 / SETPOINT_RATE_HZ
        while not self._closing.wait(period):
            with self._lock:
                streaming, sp, t = self._streaming, self._setpoint, self._setpoint_time_s
            if not streaming:
                continue
            if time.monotonic() - t > SETPOINT_MAX_AGE_S:
                sp = mp.setpoint_from_body(0.0, 0.0, 0.0)
            self._send_setpoint(sp)

    def _read(self) -> None:
        while not self._closing.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, mavutil.mavlink.MAVError) as exc:
                self._report("malformed_input", f"{self.name}: {exc}")
                continue
            self._report_foreign()
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "BAD_DATA":
                self._report("malformed_input", f"{self.name}: undecodable MAVLink bytes")
                continue
            if self._tlog is not None:
                self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + msg.get_msgbuf())
            if msg.get_srcSystem() != self._target[0]:
                continue
            try:
                self._handle(kind, msg)
            except (MessageError, ValueError, TypeError) as exc:
                self._report("malformed_input", f"{self.name}: {kind} refused ({exc})")

    def _report_foreign(self) -> None:
        foreign = getattr(self._conn, "foreign", {})
        for sender in set(foreign) - self._foreign_reported:
            self._foreign_reported.add(sender)
            self._report("malformed_input", f"{self.name}: ignoring MAVLink from {sender[0]}:{sender[1]} (not the "
                                            f"autopilot, which sends from {self._conn.peer[0]}:{self._conn.peer[1]})")

    def _on_heartbeat(self, msg) -> None:
        with self._lock:
            self._state["mode"] = mp.flight_mode_of(self.autopilot, msg.custom_mode)
            self._state["armed"] = bool(msg.base_mode & mp.MAV_MODE_FLAG_SAFETY_ARMED)

    def _handle(self, kind: str, msg) -> None:
        if kind == "HEARTBEAT":
            if mp.autopilot_of(msg.autopilot) is not None:
                self._on_heartbeat(msg)
            return
        if kind == "COMMAND_ACK":
            with self._ack_event:
                self._acks[msg.command] = msg.result
                self._ack_event.notify_all()
            return
        if kind == "STATUSTEXT":
            text = mp.statustext_of(msg.text)[:200]
            with self._lock:
                self._texts.append((time.monotonic(), int(msg.severity), text))
            if msg.severity <= mp.MAV_SEVERITY_WARNING:
                self._report("autopilot_text", f"{self.name}: {text}")
            return
        updates = {}
        if kind == "ATTITUDE":
            updates = {"roll_rad": float(msg.roll), "pitch_rad": float(msg.pitch),
                       "yaw_rad": mp.yaw_from_ned(float(msg.yaw))}
        elif kind == "LOCAL_POSITION_NED":
            updates = {"x_m": float(msg.y), "y_m": float(msg.x), "altitude_m": -float(msg.z),
                       "v_ned": (float(msg.vx), float(msg.vy), float(msg.vz)), "local": True}
        elif kind == "GLOBAL_POSITION_INT":
            lat, lon = msg.lat / 1e7, msg.lon / 1e7
            updates = {"lat_deg": lat, "lon_deg": lon, "amsl_minus_relative_m": (msg.alt - msg.relative_alt) / 1000.0}
            with self._lock:
                local = self._state.get("local", False)
            if not local:
                if self._geo_origin is None:
                    self._geo_origin = GeoOrigin(lat, lon)
                x, y = self._geo_origin.to_enu(lat, lon)
                updates.update(x_m=x, y_m=y, altitude_m=msg.relative_alt / 1000.0,
                               v_ned=(msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0))
        elif kind == "SYS_STATUS":
            if msg.battery_remaining >= 0:
                updates["battery_percent"] = float(msg.battery_remaining)
            if msg.voltage_battery != 65535:
                updates["battery_voltage_v"] = msg.voltage_battery / 1000.0
        elif kind == "BATTERY_STATUS":
            if msg.battery_remaining >= 0:
                updates["battery_percent"] = float(msg.battery_remaining)
        else:
            return
        mp.checked_state(updates)
        with self._lock:
            candidate = {**self._state, **updates}
        telemetry = self._telemetry_of(candidate) if kind in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT") else None
        with self._lock:
            self._state = candidate
        if telemetry is not None:
            self._store_telemetry(telemetry)

    def _telemetry_of(self, s: dict) -> Telemetry | None:
        if "x_m" not in s or "yaw_rad" not in s:
            return None
        north, east, down = s["v_ned"]
        forward, right = world_to_body_velocity(east, north, s["yaw_rad"])
        return Telemetry(
            time_s=time.monotonic(), x_m=s["x_m"], y_m=s["y_m"], altitude_m=s["altitude_m"], yaw_rad=s["yaw_rad"],
            forward_mps=forward, right_mps=right, up_mps=-down,
            roll_rad=s.get("roll_rad", 0.0), pitch_rad=s.get("pitch_rad", 0.0), lat_deg=s.get("lat_deg"),
            lon_deg=s.get("lon_deg"), battery_percent=s.get("battery_percent", 100.0),
            battery_voltage_v=s.get("battery_voltage_v"), mode=s.get("mode", ""), armed=s.get("armed", False))
