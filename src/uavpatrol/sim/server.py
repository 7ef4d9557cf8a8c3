"""``uavpatrol simulate serve``: the simulator as its own process, flown over real protocols.

One simulated drone (:class:`SimVehicle` over :class:`uavpatrol.sim.env.PatrolEnv`),
stepped in real time at ``rate_hz``, with up to four endpoints on loopback or a network:

- our sim protocol on TCP ``sim_port`` (:mod:`uavpatrol.link.sim_vehicle`): JPEG frames and
  telemetry out, commands in (``uavpatrol fly --link sim:HOST:PORT``);
- MAVLink like a PX4 / ArduPilot SITL (:mod:`uavpatrol.link.mav_vehicle`), sending to
  ``mavlink`` (default udpout 127.0.0.1:14540: ``uavpatrol fly --link mavlink:udp://127.0.0.1:14540``);
- the DJI app (:mod:`uavpatrol.link.djiapp_vehicle`) on ``dji_app_port`` (``--link djiapp:HOST:6665``);
- the camera as MJPEG over HTTP on ``video_port`` (``http://HOST:PORT/video.mjpg``, which
  OpenCV / FFmpeg open: the ``--video`` of the MAVLink and DJI links).

The vehicle emulates what an autopilot adds to the airframe: pre-arm checks (refused for
``prearm_wait_s`` after start, as an autopilot without a position estimate yet), arming,
take-off and landing (the reported altitude climbs / descends; the camera keeps rendering
from the patrol altitude, the env's), the disarm of a copter left armed on the ground for
:data:`DISARM_DELAY_S`, hold, return to home (straight line, then land), and the last
velocity setpoint flown on for the endpoint's timeout when setpoints stop (the sim
protocol's :data:`simproto.COMMAND_TIMEOUT_S`, ArduPilot's ``GUID_TIMEOUT``, PX4's
``COM_OF_LOSS_T``), then a hover.
Per step flown in the velocity mode it scores the TRUE pose with
:func:`uavpatrol.sim.scores.frame_scores` (the paper's direction and translation scores).

With ``walker`` set, the camera films a navigator walking the road ahead of the
drone (:mod:`uavpatrol.sim.lead_walker`, drawn by :func:`uavpatrol.sim.render.draw_navigator`
over the frame's camera effects), so that a flight recorded with ``fly --record`` labels
with ``uavpatrol label``; :attr:`SimServer.walker_truth` holds the exact label of every
step (:func:`uavpatrol.sim.truth.frame_truth`), keyed by the time stamp the sim protocol
gives its frames, and :meth:`SimServer.write_walker_truth` writes it as CSV.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import csv
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.link import simproto
from uavpatrol.link.vehicle import VEHICLE_MODES, DroneSnapshot
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.link.mjpeg_server import MjpegServer
from uavpatrol.link.sim_vehicle import SimProtocolServer
from uavpatrol.sim.lead_walker import LeadWalker, LeadWalkerConfig
from uavpatrol.sim.render import draw_navigator
from uavpatrol.sim.scores import frame_scores
from uavpatrol.sim.truth import frame_truth

TAKEOFF_CLIMB_MPS = 3.0
LAND_DESCENT_MPS = 2.0
RETURN_SPEED_MPS = 8.0
HOME_REACHED_M = 2.0
DISARM_DELAY_S = 10.0
"""A copter armed on the ground and not taking off disarms after this long [s] (ArduPilot's
DISARM_DELAY, PX4's COM_DISARM_PRFLT)."""


@dataclass(frozen=True)
class ServeConfig:
    """Endpoints (None = off) and timing of the server."""

    host: str = "127.0.0.1"
    sim_port: int | None = 5760
    mavlink: str | None = "udpout:127.0.0.1:14540"
    autopilot: str = "px4"
    dji_app_port: int | None = None
    dji_station_port: int = 6666
    dji_telemetry_period_s: float = 0.1
    video_port: int | None = None
    rate_hz: float = 10.0
    jpeg_quality: int = 85
    start_flying: bool = True
    duration_s: float | None = None
    prearm_wait_s: float = 0.0
    """Seconds after start during which arming is refused (no position estimate yet)."""
    setpoint_timeout_s: float | None = None
    """How long [s] the MAVLink side flies the last setpoint on when they stop; None: the
    autopilot's default (ArduPilot GUID_TIMEOUT 3 s, PX4 COM_OF_LOSS_T 1 s)."""
    walker: LeadWalkerConfig | None = None
    """A navigator walking ahead of the drone in its camera (None: an empty road)."""

    def __post_init__(self):
        if not 1.0 <= self.rate_hz <= 60.0:
            raise ValueError(f"simulator rate {self.rate_hz} Hz must lie in [1, 60]")
        if not 10 <= self.jpeg_quality <= 100:
            raise ValueError(f"JPEG quality {self.jpeg_quality} must lie in [10, 100]")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError("duration must be positive")
        if not 0.0 <= self.prearm_wait_s <= 600.0:
            raise ValueError(f"pre-arm wait {self.prearm_wait_s} s must lie in [0, 600]")
        if self.setpoint_timeout_s is not None and not 0.1 <= self.setpoint_timeout_s <= 60.0:
            raise ValueError(f"setpoint timeout {self.setpoint_timeout_s} s must lie in [0.1, 60]")


class SimVehicle:
    """The autopilot emulation: modes, setpoints and the command each env step gets.

    Implements :class:`uavpatrol.link.vehicle.Vehicle`; thread-safe (every endpoint
    thread calls it). ``patrol_altitude_m`` is the env's altitude.
    """

    def __init__(self, home: GeoOrigin, patrol_altitude_m: float, start_flying: bool = True,
                 prearm_wait_s: float = 0.0):
        self.home, self.patrol_altitude_m = home, patrol_altitude_m
        self._prearm_until = time.monotonic() + prearm_wait_s
        self._armed_on_ground_s: float | None = None
        self._lock = threading.Lock()
        self._mode = "hold" if start_flying else "idle"
        self._armed = start_flying
        self._altitude_m = patrol_altitude_m if start_flying else 0.0
        self._target_altitude_m = self._altitude_m
        self._setpoint = (0.0, 0.0, 0.0, 0.0)
        self._setpoint_time = -math.inf
        self._setpoint_timeout_s = simproto.COMMAND_TIMEOUT_S
        self._snapshot: DroneSnapshot | None = None
        self.commands_received = 0

    # --- Vehicle protocol ------------------------------------------------------------------
    def snapshot(self) -> DroneSnapshot:
        with self._lock:
            return self._snapshot

    def set_velocity(self, forward_mps, right_mps, yaw_rate_rps, up_mps=0.0,
                     timeout_s: float = simproto.COMMAND_TIMEOUT_S) -> None:
        values = (float(forward_mps), float(right_mps), float(yaw_rate_rps), float(up_mps))
        if not all(math.isfinite(v) for v in values):
            return
        with self._lock:
            self.commands_received += 1
            if self._mode == "velocity":
                self._setpoint, self._setpoint_time = values, time.monotonic()
                self._setpoint_timeout_s = timeout_s

    def end_takeoff(self) -> None:
        """A take-off under way stops where it is and the vehicle follows velocity setpoints
        (ArduPilot GUIDED given a setpoint mid-climb; on the ground: zero climb)."""
        with self._lock:
            if self._mode == "takeoff":
                self._mode = "velocity"
                self._target_altitude_m = self._altitude_m

    def prearm_check(self) -> str | None:
        """Why arming is refused now (None: it is not)."""
        return "no position estimate yet" if time.monotonic() < self._prearm_until else None

    def request_mode(self, mode: str) -> bool:
        if mode not in VEHICLE_MODES:
            return False
        with self._lock:
            airborne = self._armed and self._altitude_m > 0.5
            if mode in ("velocity", "hold", "return", "land") and not airborne:
                return False
            if mode in ("idle", "landed", "takeoff"):
                return False
            if mode != self._mode:
                self._setpoint, self._setpoint_time = (0.0, 0.0, 0.0, 0.0), -math.inf
            self._mode = mode
            return True

    def arm(self, armed: bool) -> bool:
        if armed and self.prearm_check() is not None:
            return False
        with self._lock:
            if self._altitude_m > 0.5:
                return armed == self._armed
            self._armed = armed
            self._mode = "idle"
            return True

    def takeoff(self, altitude_m: float) -> bool:
        with self._lock:
            if not self._armed or not 0.5 < altitude_m <= 500.0:
                return False
            self._target_altitude_m = min(altitude_m, self.patrol_altitude_m)
            self._mode = "takeoff" if self._altitude_m < self._target_altitude_m else "hold"
            return True

    # --- stepping ---------------------------------------------------------------------------
    def command(self, x_m: float, y_m: float, yaw_rad: float) -> tuple[float, float, float]:
        """The env command for this step (body forward, right [m/s], yaw rate [rad/s])."""
        with self._lock:
            mode, setpoint, age = self._mode, self._setpoint, time.monotonic() - self._setpoint_time
        if mode == "velocity" and age <= self._setpoint_timeout_s:
            return setpoint[:3]
        if mode == "return":
            distance = math.hypot(x_m, y_m)
            error = float(wrap_angle_rad(math.atan2(-y_m, -x_m) - yaw_rad))
            forward = min(RETURN_SPEED_MPS, distance / 2.0) if abs(error) < math.radians(30) else 0.0
            return forward, 0.0, max(-1.0, min(1.0, 1.5 * error))
        return 0.0, 0.0, 0.0

    def update(self, time_s: float, dt_s: float, x_m: float, y_m: float, yaw_rad: float, body_velocity,
               yaw_rate_rps: float, battery_percent: float) -> DroneSnapshot:
        """Advance take-off / landing / return by ``dt_s`` and publish the new snapshot."""
        with self._lock:
            up = 0.0
            if self._mode == "takeoff":
                up = TAKEOFF_CLIMB_MPS
                self._altitude_m = min(self._target_altitude_m, self._altitude_m + up * dt_s)
                if self._altitude_m >= self._target_altitude_m:
                    self._mode = "hold"
            elif self._mode == "return" and math.hypot(x_m, y_m) < HOME_REACHED_M:
                self._mode = "land"
            elif self._mode == "land":
                up = -LAND_DESCENT_MPS
                self._altitude_m = max(0.0, self._altitude_m + up * dt_s)
                if self._altitude_m == 0.0:
                    self._mode, self._armed = "landed", False
            on_ground = self._armed and self._altitude_m < 0.5 and self._mode != "takeoff"
            if not on_ground:
                self._armed_on_ground_s = None
            elif self._armed_on_ground_s is None:
                self._armed_on_ground_s = time.monotonic()
            elif time.monotonic() - self._armed_on_ground_s >= DISARM_DELAY_S:
                self._mode, self._armed, self._armed_on_ground_s = "idle", False, None
            lat, lon = self.home.to_geodetic(x_m, y_m)
            self._snapshot = DroneSnapshot(
                time_s=time_s, x_m=x_m, y_m=y_m, altitude_m=self._altitude_m, yaw_rad=yaw_rad,
                forward_mps=body_velocity[0], right_mps=body_velocity[1], up_mps=up, yaw_rate_rps=yaw_rate_rps,
                roll_rad=0.0, pitch_rad=0.0, lat_deg=lat, lon_deg=lon, battery_percent=battery_percent,
                battery_voltage_v=13.2 + 3.6 * battery_percent / 100.0, mode=self._mode, armed=self._armed)
            return self._snapshot


WALKER_TRUTH_COLUMNS = ("step", "time_s", "box_x", "box_y", "box_w", "box_h", "navigator_x", "navigator_y",
                        "direction", "translation", "road_width_frac", "navigator_x_m", "navigator_y_m",
                        "walk_heading_rad")
"""The walker's truth per step: ``time_s`` the env time the sim protocol stamps the frame
with; the columns of ``simulate observe``'s truth.csv otherwise (``direction`` and
``translation`` of the pair step -> step + 1)."""


@dataclass(frozen=True)
class EnvState:
    """What one env step gives the server. The position reported is the env's GPS fix when
    it has one (noisy, like a real drone's), the true one otherwise; ``true_*`` for the
    autopilot's own return-to-home and for scoring."""

    image_bgr: np.ndarray
    time_s: float
    x_m: float
    y_m: float
    true_x_m: float
    true_y_m: float
    yaw_rad: float
    body_velocity: tuple[float, float]
    yaw_rate_rps: float
    battery_percent: float
    done: bool

    @classmethod
    def of(cls, observation, info: dict, done: bool) -> "EnvState":
        pose, gps = info["pose"], info.get("gps")
        x, y = (gps["x_m"], gps["y_m"]) if gps else (pose["x_m"], pose["y_m"])
        return cls(observation, float(info["time_s"]), float(x), float(y), float(pose["x_m"]), float(pose["y_m"]),
                   float(pose["yaw_rad"]), (float(pose["forward_mps"]), float(pose["right_mps"])),
                   float(pose["yaw_rate_rps"]), float(info["battery_pct"]), done)


def _step(env, command) -> tuple[np.ndarray, dict, bool]:
    observation, _reward, terminated, truncated, info = env.step(command)
    return observation, info, bool(terminated or truncated)


class SimServer:
    """Steps ``env`` (a :class:`uavpatrol.sim.env.PatrolEnv`) in real time and serves it on
    the endpoints of ``config``; ``seed`` and ``start_pose`` go to ``env.reset``."""

    def __init__(self, env, config: ServeConfig, seed: int = 0, start_pose=None):
        if env.config.observation_order != "bgr":
            raise ValueError('the simulator serves BGR frames: build its env with EnvConfig(observation_order="bgr")')
        self.env, self.config, self.seed, self.start_pose = env, config, seed, start_pose
        home = GeoOrigin(*env.world.origin_lat_lon)
        self.vehicle = SimVehicle(home, env.config.altitude_m, config.start_flying, config.prearm_wait_s)
        self._stop = threading.Event()
        self.endpoints: list = []
        self.sim_server: SimProtocolServer | None = None
        self.video_server: MjpegServer | None = None
        self.steps = 0
        self.scores: list[tuple[float, float]] = []
        """(direction, translation) score of the TRUE pose at each step flown in the velocity mode."""
        self.walker: LeadWalker | None = None
        self.walker_truth: list[dict] = []
        """With a walker: per step, the exact label of its frame (:data:`WALKER_TRUTH_COLUMNS`)."""
        self._last_truth = None

    def open(self) -> None:
        """Reset the env (the first reset of a world builds its ground tiles: seconds) and open
        every configured endpoint, so that clients can connect before :meth:`run` steps."""
        from uavpatrol.link.djiapp_vehicle import DjiAppEndpoint
        from uavpatrol.link.mav_vehicle import MavlinkVehicleEndpoint

        observation, info = self.env.reset(seed=self.seed, start=self.start_pose)
        self._state = EnvState.of(observation, info, False)
        self._update_vehicle(self._state)
        if self.config.walker is not None:
            self.walker = self._start_walker(self._state)
        cfg = self.config
        if cfg.sim_port is not None:
            self.sim_server = SimProtocolServer(self.vehicle, cfg.host, cfg.sim_port, cfg.rate_hz).start()
            self.endpoints.append(self.sim_server)
        if cfg.video_port is not None:
            self.video_server = MjpegServer(cfg.host, cfg.video_port).start()
            self.endpoints.append(self.video_server)
        if cfg.mavlink:
            self.endpoints.append(MavlinkVehicleEndpoint(self.vehicle, cfg.mavlink, cfg.autopilot,
                                                         cfg.setpoint_timeout_s).start())
        if cfg.dji_app_port is not None:
            self.endpoints.append(DjiAppEndpoint(self.vehicle, self.vehicle.home, cfg.host, cfg.dji_app_port,
                                                 cfg.dji_station_port, cfg.dji_telemetry_period_s).start())

    def stop(self) -> None:
        """End :meth:`run` (from another thread or a signal handler)."""
        self._stop.set()

    def close(self) -> None:
        self._stop.set()
        for endpoint in self.endpoints:
            endpoint.close()

    def _update_vehicle(self, state: "EnvState") -> DroneSnapshot:
        return self.vehicle.update(state.time_s, self.env.config.dt_s, state.x_m, state.y_m, state.yaw_rad,
                                   state.body_velocity, state.yaw_rate_rps, state.battery_percent)

    def _start_walker(self, state: "EnvState") -> LeadWalker:
        """The walker starts under the drone, on its start leg (the first of the env's route)."""
        roads, leg = self.env.world.roads, self.env.route[0]
        nearest = roads.nearest((state.true_x_m, state.true_y_m))
        arc = nearest.arc_m if leg.from_start else roads.road(leg.road_id).length_m - nearest.arc_m
        return LeadWalker(roads, leg, arc, self.config.walker, np.random.default_rng(self.seed))

    def _film_walker(self, state: "EnvState") -> np.ndarray:
        """The frame with the walker drawn in; its truth row, labelled once the next step is known."""
        pose, navigator = self.env.pose, self.walker.state
        if self._last_truth is not None:
            self._label_last_truth(navigator)
        truth = frame_truth(self.env.intrinsics, self.env.world.roads, self.steps, state.time_s, pose, navigator)
        self._last_truth = truth
        box = truth.box
        self.walker_truth.append({
            "step": self.steps, "time_s": round(state.time_s, 6), "box_x": box.x_px, "box_y": box.y_px,
            "box_w": box.width_px, "box_h": box.height_px, "navigator_x": box.centre_u_px,
            "navigator_y": box.centre_v_px, "direction": None, "translation": None,
            "navigator_x_m": float(navigator.position_m[0]), "navigator_y_m": float(navigator.position_m[1]),
            "walk_heading_rad": navigator.heading_rad, "road_width_frac": truth.road_width_frac})
        return draw_navigator(state.image_bgr.copy(), self.env.intrinsics, pose, navigator)

    def _label_last_truth(self, navigator) -> None:
        last = self._last_truth
        labelled = frame_truth(self.env.intrinsics, self.env.world.roads, last.frame, last.time_s, last.pose,
                               last.navigator, self.env.pose, navigator)
        self.walker_truth[-1].update(direction=labelled.direction, translation=labelled.translation)

    def write_walker_truth(self, path) -> Path:
        """Write :attr:`walker_truth` as CSV (:data:`WALKER_TRUTH_COLUMNS`; numbers in px, m,
        rad; the last step's labels empty); ValueError without a walker."""
        if self.walker is None:
            raise ValueError("this server films no walker: give ServeConfig(walker=...)")
        path = Path(path)
        with path.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(WALKER_TRUTH_COLUMNS)
            for row in self.walker_truth:
                writer.writerow(["" if row[c] is None else (f"{row[c]:.6g}" if isinstance(row[c], float) else row[c])
                                 for c in WALKER_TRUTH_COLUMNS])
        return path

    def run(self) -> None:
        """Step the env in real time (after :meth:`open`) until :meth:`stop`, the duration, or
        the episode's end (off the roads, battery empty, time limit)."""
        state, dt = self._state, self.env.config.dt_s
        started = time.monotonic()
        next_time = started
        while not self._stop.is_set():
            snapshot = self._update_vehicle(state)
            image = state.image_bgr if self.walker is None else self._film_walker(state)
            ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.config.jpeg_quality])
            if ok:
                if self.sim_server is not None:
                    self.sim_server.broadcast(snapshot, self.steps, jpeg.tobytes())
                if self.video_server is not None:
                    self.video_server.publish(jpeg.tobytes())
            if snapshot.mode == "velocity":
                self.scores.append(frame_scores(self.env.world.roads, self.env.intrinsics, self.env.pose))
            if state.done or (self.config.duration_s is not None
                              and time.monotonic() - started >= self.config.duration_s):
                break
            next_time += dt
            if self._stop.wait(max(0.0, next_time - time.monotonic())):
                break
            command = self.vehicle.command(state.true_x_m, state.true_y_m, state.yaw_rad)
            state = EnvState.of(*_step(self.env, command))
            if self.walker is not None:
                self.walker.advance(dt, (state.true_x_m, state.true_y_m), state.yaw_rad, state.body_velocity[0])
            self.steps += 1

    def mean_scores(self) -> tuple[float, float] | None:
        """Mean (direction, translation) score x 100 over the steps flown, or None if none."""
        if not self.scores:
            return None
        n = len(self.scores)
        return 100.0 * sum(s[0] for s in self.scores) / n, 100.0 * sum(s[1] for s in self.scores) / n
