"""The autopilot side of MAVLink: makes a :class:`~uavpatrol.link.vehicle.Vehicle` look
like a PX4 (or ArduPilot) SITL to any ground station or offboard program.

Like PX4 SITL it sends from its own UDP port to the offboard port (``udpout`` to
127.0.0.1:14540 by default) and answers whoever talks back. Out: HEARTBEAT (1 Hz, the
mode in ``custom_mode``, armed in ``base_mode``), LOCAL_POSITION_NED, GLOBAL_POSITION_INT,
ATTITUDE, SYS_STATUS at :data:`TELEMETRY_RATE_HZ` and BATTERY_STATUS at 1 Hz. In:
SET_POSITION_TARGET_LOCAL_NED (body or local NED velocity + yaw rate; taken in the velocity
mode), COMMAND_LONG (ARM_DISARM, DO_SET_MODE, NAV_TAKEOFF, NAV_RETURN_TO_LAUNCH,
NAV_LAND, SET_MESSAGE_INTERVAL) answered by COMMAND_ACK, SET_MODE.

Where a flight depends on it, each dialect behaves as its autopilot does:

- PX4: OFFBOARD is refused unless setpoints arrived in the last 0.5 s; the last setpoint
  is flown on until :data:`PX4_OFFBOARD_LOSS_S` (COM_OF_LOSS_T) without setpoints, then
  the vehicle holds (leaves OFFBOARD). Setpoints during a take-off (AUTO_TAKEOFF) are
  ignored.
- ArduPilot: GUIDED is accepted without a prior stream; a velocity setpoint during a
  GUIDED take-off ends the climb where it is (zero climb on the ground, and a copter left
  armed on the ground disarms after 10 s); the last setpoint is flown on for
  :data:`ARDUPILOT_GUID_TIMEOUT_S` (GUID_TIMEOUT), then the vehicle stops and stays GUIDED.
- Both: a refused arm (pre-arm checks failing) comes with a STATUSTEXT giving the reason
  (:data:`mavproto.PREARM_TEXT`) before its COMMAND_ACK (ArduPilot FAILED, PX4 DENIED).

For third-party clients (MAVSDK, QGroundControl) it also keeps the few parameters they
set or read (:data:`PARAMETERS`: PARAM_SET / PARAM_REQUEST_READ / PARAM_REQUEST_LIST,
answered by PARAM_VALUE; a PX4 NAV_TAKEOFF without an altitude climbs to
``MIS_TAKEOFF_ALT``), sends HOME_POSITION at 1 Hz and reports its sensors healthy in
SYS_STATUS.
"""

from __future__ import annotations

import math
import os
import threading
import time

from uavpatrol.geometry.conventions import body_to_world_velocity
from uavpatrol.link import mavproto as mp
from uavpatrol.link.vehicle import DroneSnapshot, Vehicle

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set before the import)

TELEMETRY_RATE_HZ = 10.0
PX4_OFFBOARD_LOSS_S = 1.0
PX4_OFFBOARD_ENTRY_S = 0.5
ARDUPILOT_GUID_TIMEOUT_S = 3.0
PARAMETERS = {"px4": {"MIS_TAKEOFF_ALT": 2.5, "COM_OF_LOSS_T": PX4_OFFBOARD_LOSS_S},
              "ardupilot": {"GUID_TIMEOUT": ARDUPILOT_GUID_TIMEOUT_S, "PILOT_TKOFF_ALT": 0.0}}
"""The parameters each dialect keeps, with their defaults (the autopilots' own)."""
HEALTHY_SENSORS = 1 | 2 | 4 | 8 | 32
"""SYS_STATUS sensor bits reported present, enabled and healthy: gyro, accel, mag, baro, GPS."""
HOME_AMSL_M = 488.0
"""Home altitude above mean sea level [m] (PX4 SITL's default), so AMSL and relative differ."""
_MAV = mavutil.mavlink


class MavlinkVehicleEndpoint:
    """Speaks for ``vehicle`` as ``autopilot`` ('px4' or 'ardupilot') on ``device`` (pymavlink
    form); ``setpoint_timeout_s``: how long the last setpoint is flown on (None: the
    autopilot's default, :data:`PX4_OFFBOARD_LOSS_S` or :data:`ARDUPILOT_GUID_TIMEOUT_S`)."""

    def __init__(self, vehicle: Vehicle, device: str = "udpout:127.0.0.1:14540", autopilot: str = "px4",
                 setpoint_timeout_s: float | None = None):
        if autopilot not in mp.AUTOPILOTS:
            raise ValueError(f"autopilot {autopilot!r} not one of {', '.join(mp.AUTOPILOTS)}")
        self.vehicle, self.autopilot = vehicle, autopilot
        default = PX4_OFFBOARD_LOSS_S if autopilot == "px4" else ARDUPILOT_GUID_TIMEOUT_S
        self.setpoint_timeout_s = default if setpoint_timeout_s is None else setpoint_timeout_s
        self.parameters = dict(PARAMETERS[autopilot])
        self.parameters["COM_OF_LOSS_T" if autopilot == "px4" else "GUID_TIMEOUT"] = self.setpoint_timeout_s
        self._conn = mavutil.mavlink_connection(device, source_system=1, source_component=1, robust_parsing=True)
        self._send_lock = threading.Lock()
        self._closing = threading.Event()
        self._last_setpoint_s: float | None = None
        self._t0 = time.monotonic()
        self._threads = [threading.Thread(target=t, name=f"mavlink vehicle {n}", daemon=True)
                         for n, t in (("out", self._send_loop), ("in", self._receive_loop))]
        self.refused = 0
        """Messages refused (bad values, unknown frames, undecodable bytes)."""

    def start(self) -> "MavlinkVehicleEndpoint":
        for thread in self._threads:
            thread.start()
        return self

    def close(self) -> None:
        self._closing.set()
        for thread in self._threads:
            thread.join(2.0)
        self._conn.close()

    def _ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF

    def _send(self, fn: str, *args) -> None:
        with self._send_lock:
            try:
                getattr(self._conn.mav, fn)(*args)
            except OSError:
                pass  # nobody listening yet (PX4 SITL keeps sending too)

    # --- out ---------------------------------------------------------------------------------
    def _heartbeat(self, s: DroneSnapshot) -> None:
        flight_mode = {"idle": "hold", "landed": "hold"}.get(s.mode, s.mode)
        custom, _, _ = mp.custom_mode_for(self.autopilot, flight_mode)
        base = mp.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mp.MAV_MODE_FLAG_SAFETY_ARMED if s.armed else 0)
        autopilot = mp.MAV_AUTOPILOT_PX4 if self.autopilot == "px4" else mp.MAV_AUTOPILOT_ARDUPILOTMEGA
        status = _MAV.MAV_STATE_ACTIVE if s.armed else _MAV.MAV_STATE_STANDBY
        self._send("heartbeat_send", _MAV.MAV_TYPE_QUADROTOR, autopilot, base, custom, status)

    def _telemetry(self, s: DroneSnapshot) -> None:
        ms = self._ms()
        east, north = body_to_world_velocity(s.forward_mps, s.right_mps, s.yaw_rad)
        down = -s.up_mps
        self._send("local_position_ned_send", ms, s.y_m, s.x_m, -s.altitude_m, north, east, down)
        self._send("global_position_int_send", ms, round(s.lat_deg * 1e7), round(s.lon_deg * 1e7),
                   round((HOME_AMSL_M + s.altitude_m) * 1000), round(s.altitude_m * 1000), round(north * 100),
                   round(east * 100), round(down * 100), round(math.degrees(mp.ned_from_yaw(s.yaw_rad)) % 360 * 100))
        self._send("attitude_send", ms, s.roll_rad, s.pitch_rad, mp.ned_from_yaw(s.yaw_rad), 0.0, 0.0,
                   -s.yaw_rate_rps)
        self._send("sys_status_send", HEALTHY_SENSORS, HEALTHY_SENSORS, HEALTHY_SENSORS, 500,
                   round(s.battery_voltage_v * 1000), -1, round(s.battery_percent), 0, 0, 0, 0, 0, 0)

    def _send_loop(self) -> None:
        period = 1.0 / TELEMETRY_RATE_HZ
        tick = 0
        next_time = time.monotonic()
        while not self._closing.is_set():
            s = self.vehicle.snapshot()
            if tick % round(TELEMETRY_RATE_HZ) == 0:
                self._heartbeat(s)
                self._send("battery_status_send", 0, 0, 0, 2500, [round(s.battery_voltage_v * 1000)] + [65535] * 9,
                           -1, -1, -1, round(s.battery_percent))
                home = self.vehicle.home
                self._send("home_position_send", round(home.lat_deg * 1e7), round(home.lon_deg * 1e7),
                           round(HOME_AMSL_M * 1000), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0)
            self._telemetry(s)
            self._offboard_loss(s)
            tick += 1
            next_time += period
            self._closing.wait(max(0.0, next_time - time.monotonic()))

    def _offboard_loss(self, s: DroneSnapshot) -> None:
        if self.autopilot == "px4" and s.mode == "velocity":
            last = self._last_setpoint_s
            if last is None or time.monotonic() - last > self.setpoint_timeout_s:
                self.vehicle.request_mode("hold")

    # --- in ------------------------------------------------------------------------------------
    def _receive_loop(self) -> None:
        while not self._closing.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, _MAV.MAVError):
                self.refused += 1
                continue
            if msg is None:
                continue
            try:
                self._handle(msg)
            except (ValueError, TypeError, OverflowError):
                self.refused += 1

    def _ack(self, command: int, accepted: bool, refused: int = _MAV.MAV_RESULT_DENIED) -> None:
        self._send("command_ack_send", command, _MAV.MAV_RESULT_ACCEPTED if accepted else refused)

    def _arm(self, command: int, armed: bool) -> None:
        reason = self.vehicle.prearm_check() if armed else None
        if reason is not None:
            self._send("statustext_send", _MAV.MAV_SEVERITY_CRITICAL, mp.PREARM_TEXT[self.autopilot].encode())
            self._ack(command, False, _MAV.MAV_RESULT_FAILED if self.autopilot == "ardupilot" else _MAV.MAV_RESULT_DENIED)
            return
        self._ack(command, self.vehicle.arm(armed))

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self.refused += 1
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            s = self.vehicle.snapshot()
            forward, right, yaw_rate, up = mp.body_from_setpoint(msg.coordinate_frame, msg.type_mask, msg.vx,
                                                                 msg.vy, msg.vz, msg.yaw_rate, s.yaw_rad)
            self._last_setpoint_s = time.monotonic()
            if self.autopilot == "ardupilot":
                self.vehicle.end_takeoff()
            self.vehicle.set_velocity(forward, right, yaw_rate, up, timeout_s=self.setpoint_timeout_s)
        elif kind == "COMMAND_LONG":
            self._command(msg)
        elif kind == "SET_MODE":
            self._set_mode_number(int(msg.custom_mode), 0, 0)
        elif kind == "PARAM_SET":
            name = mp.statustext_of(msg.param_id)
            if name in self.parameters and math.isfinite(msg.param_value):
                self.parameters[name] = float(msg.param_value)
            self._param_value(name)
        elif kind == "PARAM_REQUEST_READ":
            names = list(self.parameters)
            self._param_value(names[msg.param_index] if 0 <= msg.param_index < len(names)
                              else mp.statustext_of(msg.param_id))
        elif kind == "PARAM_REQUEST_LIST":
            for name in self.parameters:
                self._param_value(name)

    def _param_value(self, name: str) -> None:
        """PARAM_VALUE of ``name`` (nothing for a parameter this autopilot does not keep)."""
        if name in self.parameters:
            self._send("param_value_send", name.encode(), self.parameters[name], _MAV.MAV_PARAM_TYPE_REAL32,
                       len(self.parameters), list(self.parameters).index(name))

    def _command(self, msg) -> None:
        command = msg.command
        if command == _MAV.MAV_CMD_COMPONENT_ARM_DISARM:
            self._arm(command, msg.param1 > 0.5)
        elif command == _MAV.MAV_CMD_DO_SET_MODE:
            self._ack(command, self._set_mode_number(int(msg.param2), int(msg.param2), int(msg.param3)))
        elif command == _MAV.MAV_CMD_NAV_TAKEOFF:
            altitude = msg.param7 - HOME_AMSL_M if self.autopilot == "px4" else msg.param7
            if self.autopilot == "px4" and not math.isfinite(msg.param7):
                altitude = self.parameters["MIS_TAKEOFF_ALT"]  # PX4: no altitude given, its default
            self._ack(command, math.isfinite(altitude) and 1.0 <= altitude <= 500.0 and self.vehicle.takeoff(altitude))
        elif command == _MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._ack(command, self.vehicle.request_mode("return"))
        elif command == _MAV.MAV_CMD_NAV_LAND:
            self._ack(command, self.vehicle.request_mode("land"))
        elif command == _MAV.MAV_CMD_SET_MESSAGE_INTERVAL:
            self._ack(command, True)
        else:
            self._ack(command, False)

    def _set_mode_number(self, custom_or_main: int, main: int, sub: int) -> bool:
        """DO_SET_MODE / SET_MODE: PX4 gives main + sub mode, ArduPilot the mode number."""
        if self.autopilot == "px4":
            if main == 0:  # SET_MODE carries the packed custom_mode
                main, sub = (custom_or_main >> 16) & 0xFF, (custom_or_main >> 24) & 0xFF
            mode = mp.flight_mode_of("px4", (main << 16) | (sub << 24))
            if mode == "velocity":
                last = self._last_setpoint_s
                if last is None or time.monotonic() - last > PX4_OFFBOARD_ENTRY_S:
                    return False
        else:
            mode = mp.flight_mode_of("ardupilot", custom_or_main)
            if mode == "velocity" and self.vehicle.snapshot().mode in ("idle", "landed"):
                return True  # GUIDED on the ground: accepted, the takeoff follows
        if mode == "other":
            return False
        return self.vehicle.request_mode(mode)
