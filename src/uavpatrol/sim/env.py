"""Closed-loop flight over a simulated world: a :class:`gymnasium.Env`.

``PatrolEnv(world, config)``; ``reset(seed=None, options=None) -> (observation, info)``
(``options={"start": StartPose(...)}``, or ``start=`` directly);
``step(action) -> (observation, reward, terminated, truncated, info)``. An action is
``(forward_mps, right_mps, yaw_rate_rps)`` in the body frame
(:mod:`uavpatrol.geometry.conventions`: right positive, yaw rate positive = left),
applied for ``dt_s`` (0.1 s: 10 Hz) through :mod:`uavpatrol.sim.dynamics`; the action
space is the dynamics' limits (the paper's ranges: 10 m/s, 3 m/s, pi/2 rad/s by default)
and commands beyond them are clipped. The observation is the downward camera's frame
(400x225 uint8, RGB by default; ``EnvConfig(observation_order="bgr")`` gives the BGR
frames that the flight's policies take), the same camera model and photometric effects
as observation footage. ``info`` holds the pose, a noisy GPS fix, the battery, the time
and the ground truth of the road below. ``uavpatrol/Patrol-v0`` (:mod:`uavpatrol.sim.gym`)
is this env for ``gymnasium.make``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.messages import CONTROL_RATE_HZ
from uavpatrol.sim import dynamics
from uavpatrol.sim.dynamics import DroneState, DynamicsConfig
from uavpatrol.sim.navigator import Leg, random_route, random_start_leg
from uavpatrol.sim.photometric import Photometric, PhotometricConfig
from uavpatrol.sim.render import render_frame
from uavpatrol.sim.roads import RoadNetwork
from uavpatrol.sim.tracking_drone import OrnsteinUhlenbeck

DEFAULT_START_ARC_M = 5.0
"""How far into its first road a random start lies [m]."""

OBSERVATION_ORDERS = ("rgb", "bgr")
"""Channel orders an observation can have: RGB for Gymnasium users, BGR for the flight's
policies (OpenCV's order, the order of every frame a drone link delivers)."""


@dataclass(frozen=True)
class GpsConfig:
    """GPS error: a slowly wandering bias (Gauss-Markov, ``bias_sigma_m``) plus white noise [m]."""

    enabled: bool = True
    bias_sigma_m: float = 2.0
    bias_time_s: float = 60.0
    noise_sigma_m: float = 1.0

    def __post_init__(self):
        if self.bias_sigma_m < 0 or self.noise_sigma_m < 0 or not self.bias_time_s > 0:
            raise ValueError("GPS sigmas must be >= 0 and the bias time constant positive")


@dataclass(frozen=True)
class BatteryConfig:
    """Drain: 100 % over ``hover_minutes`` of hovering, faster by ``speed_drain_per_mps2 * speed**2``."""

    hover_minutes: float = 25.0
    speed_drain_per_mps2: float = 0.005

    def __post_init__(self):
        if not self.hover_minutes > 0 or self.speed_drain_per_mps2 < 0:
            raise ValueError("hover_minutes must be positive and speed_drain_per_mps2 >= 0")


@dataclass(frozen=True)
class StartPose:
    """Where an episode starts: on ``road_id`` (``arc_m`` along it) or leaving ``node_id``;
    ``heading_rad`` picks the direction (default: along the road, or a random branch): on a
    road, the way along which the road heads closest to it at ``arc_m`` from where that way
    starts (a curved road's two ways may both head within 90 deg of it);
    ``offset_m`` to the right of the road. All None: a random road, ``DEFAULT_START_ARC_M`` from an end."""

    road_id: int | None = None
    node_id: int | None = None
    heading_rad: float | None = None
    arc_m: float = 0.0
    offset_m: float = 0.0


@dataclass(frozen=True)
class EnvConfig:
    width_px: int = 400
    height_px: int = 225
    hfov_deg: float = 70.0
    altitude_m: float = 60.0
    pitch_from_nadir_rad: float = 0.0
    dt_s: float = 1.0 / CONTROL_RATE_HZ
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    photometric: PhotometricConfig = field(default_factory=PhotometricConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    route_min_length_m: float = 1000.0
    max_time_s: float = 900.0
    """Episode length; then ``truncated``."""
    max_road_distance_m: float = 40.0
    """Farther than this from every centre line ends the episode (``terminated``)."""
    lookahead_limit_m: float = 3000.0
    """How far along the road the next intersection is looked for."""
    observation_order: str = "rgb"
    """Channel order of observations, one of :data:`OBSERVATION_ORDERS` (``render()`` is RGB either way)."""

    def __post_init__(self):
        if self.observation_order not in OBSERVATION_ORDERS:
            raise ValueError(f"observation_order must be one of {OBSERVATION_ORDERS}, got {self.observation_order!r}")
        CameraIntrinsics.from_hfov(self.width_px, self.height_px, self.hfov_deg)
        CameraPose(0.0, 0.0, self.altitude_m, 0.0, self.pitch_from_nadir_rad)
        if not 0.0 < self.dt_s <= 1.0:
            raise ValueError(f"dt_s must lie in (0, 1] s, got {self.dt_s}")
        if min(self.route_min_length_m, self.max_time_s, self.max_road_distance_m, self.lookahead_limit_m) <= 0:
            raise ValueError("route length, episode time, road distance and lookahead limits must be positive")


def leg_point(roads: RoadNetwork, leg: Leg, arc_m: float) -> tuple[np.ndarray, float]:
    """Position [m] and walking heading [rad] at ``arc_m`` along a leg from its start node."""
    length = roads.road(leg.road_id).length_m
    point, heading = roads.point_at(leg.road_id, arc_m if leg.from_start else length - arc_m)
    return point, heading if leg.from_start else float(wrap_angle_rad(heading + math.pi))


def next_intersection(roads: RoadNetwork, leg: Leg, distance_m: float, limit_m: float) -> dict | None:
    """The first node with three or more roads (or a dead end) reached along ``leg`` and the
    roads beyond, ``distance_m`` being what is left of ``leg``; None past ``limit_m``."""
    while distance_m <= limit_m:
        node = leg.end_node(roads)
        branches = [b for b in roads.branches(node) if Leg(b.road_id, b.from_start) != leg.reversed()]
        if len(branches) != 1:
            x, y = roads.nodes[node]
            return {"node_id": node, "x_m": float(x), "y_m": float(y), "distance_m": float(distance_m),
                    "kind": "dead_end" if not branches else "junction",
                    "branch_headings_rad": [float(b.heading_rad) for b in branches]}
        leg = Leg(branches[0].road_id, branches[0].from_start)
        distance_m += roads.road(leg.road_id).length_m
    return None


def road_truth(roads: RoadNetwork, x_m: float, y_m: float, yaw_rad: float, limit_m: float) -> dict:
    """The road below a drone, oriented along its heading: nearest centre-line point, road heading,
    signed distance (positive = the drone is right of the centre line), width, next intersection."""
    nearest = roads.nearest((x_m, y_m))
    forward = abs(float(wrap_angle_rad(nearest.heading_rad - yaw_rad))) <= math.pi / 2
    heading = nearest.heading_rad if forward else nearest.heading_rad + math.pi
    length = roads.road(nearest.road_id).length_m
    left = length - nearest.arc_m if forward else nearest.arc_m
    return {
        "centre_x_m": float(nearest.point_m[0]), "centre_y_m": float(nearest.point_m[1]),
        "road_id": nearest.road_id, "road_heading_rad": float(wrap_angle_rad(heading)),
        "offset_m": float(nearest.offset_m if forward else -nearest.offset_m),
        "road_width_m": nearest.width_m,
        "next_intersection": next_intersection(roads, Leg(nearest.road_id, forward), left, limit_m),
    }


class PatrolEnv(gymnasium.Env):
    """A drone over ``world`` (a :class:`uavpatrol.sim.world.World`).

    ``observation_space``: ``Box(0, 255, (height_px, width_px, 3), uint8)`` in the order of
    ``config.observation_order``. ``action_space``: ``Box`` of ``(forward_mps, right_mps,
    yaw_rate_rps)`` within +-``config.dynamics``' limits. ``render_mode`` None or
    ``"rgb_array"`` (``render()`` returns the latest frame, RGB). ValueError for an unknown
    render mode.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_RATE_HZ}

    def __init__(self, world, config: EnvConfig | None = None, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.world, self.config, self.render_mode = world, config or EnvConfig(), render_mode
        self.metadata = {**PatrolEnv.metadata, "render_fps": 1.0 / self.config.dt_s}
        self.intrinsics = CameraIntrinsics.from_hfov(self.config.width_px, self.config.height_px,
                                                     self.config.hfov_deg)
        self.observation_space = spaces.Box(0, 255, (self.config.height_px, self.config.width_px, 3), np.uint8)
        limits = self.config.dynamics
        high = np.array([limits.max_forward_mps, limits.max_right_mps, limits.max_yaw_rate_rps], dtype=np.float32)
        self.action_space = spaces.Box(-high, high, dtype=np.float32)
        self._seeds = np.random.SeedSequence()
        self.state: DroneState | None = None
        self._frame_bgr: np.ndarray | None = None

    def _start(self, rng: np.random.Generator, start: StartPose) -> tuple[Leg, float]:
        roads = self.world.roads
        if start.road_id is not None:
            leg = Leg(start.road_id, True)
            if start.heading_rad is not None:  # the way along which the road at arc_m heads closest to it
                leg = min((leg, leg.reversed()), key=lambda way: abs(float(wrap_angle_rad(
                    leg_point(roads, way, start.arc_m)[1] - start.heading_rad))))
            return leg, start.arc_m
        if start.node_id is not None:
            branches = roads.branches(start.node_id)
            if start.heading_rad is None:
                branch = branches[int(rng.integers(len(branches)))]
            else:
                branch = min(branches, key=lambda b: abs(float(wrap_angle_rad(b.heading_rad - start.heading_rad))))
            return Leg(branch.road_id, branch.from_start), start.arc_m
        leg = random_start_leg(roads, rng)
        # A few metres in, so that the road below is not ambiguous as it is on a junction node.
        return leg, max(start.arc_m, min(DEFAULT_START_ARC_M, roads.road(leg.road_id).length_m / 2))

    def reset(self, *, seed: int | None = None, options: dict | None = None, start: StartPose | None = None):
        """Start an episode; ``seed`` makes it (and the following ones) reproducible.

        ``options`` may hold ``"start"``: a :class:`StartPose` or a dict of its fields
        (``start=`` gives one directly); no start: a random road. ValueError for an
        unknown option, a start given both ways, or a start road or node not in the world.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"start"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; the one option is 'start' (a StartPose)")
        if "start" in options:
            if start is not None:
                raise ValueError("give the start pose either as start= or as options['start'], not both")
            start = options["start"]
            start = StartPose(**start) if isinstance(start, dict) else start
        if seed is not None:
            self._seeds = np.random.SeedSequence(seed)
        start_rng, gps_rng, camera_rng = (np.random.default_rng(s) for s in self._seeds.spawn(3))
        cfg, roads = self.config, self.world.roads
        start = start or StartPose()
        if start.road_id is not None and start.road_id not in {r.id for r in roads.roads}:
            raise ValueError(f"start road {start.road_id} is not in the world")
        if start.node_id is not None and start.node_id not in roads.nodes:
            raise ValueError(f"start node {start.node_id} is not in the world")
        leg, arc = self._start(start_rng, start)
        self.route = random_route(roads, start_rng, leg, cfg.route_min_length_m + arc)
        point, heading = leg_point(roads, leg, arc)
        heading = heading if start.heading_rad is None else start.heading_rad
        point = point + start.offset_m * np.array([math.sin(heading), -math.cos(heading)])
        self.state = DroneState(float(point[0]), float(point[1]), cfg.altitude_m, float(wrap_angle_rad(heading)))
        self.time_s, self.battery_pct = 0.0, 100.0
        self._gps_rng = gps_rng
        self._gps_bias = OrnsteinUhlenbeck(cfg.gps.bias_sigma_m, cfg.gps.bias_time_s, gps_rng, size=2)
        self._effects = None
        if cfg.photometric.enabled:
            self._effects = Photometric(cfg.photometric, camera_rng, cfg.width_px, cfg.height_px)
        return self._observe(), self._info()

    @property
    def pose(self) -> CameraPose:
        s = self.state
        return CameraPose(s.x_m, s.y_m, s.altitude_m, s.yaw_rad, self.config.pitch_from_nadir_rad)

    def _observe(self) -> np.ndarray:
        self._frame_bgr = render_frame(self.world, self.intrinsics, self.pose, None, self._effects, self.config.dt_s)
        if self.config.observation_order == "bgr":
            return self._frame_bgr
        return cv2.cvtColor(self._frame_bgr, cv2.COLOR_BGR2RGB)

    def render(self) -> np.ndarray | None:
        """The latest frame ``(height_px, width_px, 3)`` uint8 RGB (a copy); None before
        :meth:`reset` or when ``render_mode`` is None."""
        if self.render_mode is None or self._frame_bgr is None:
            return None
        return cv2.cvtColor(self._frame_bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        """Drop the latest frame; the world stays (it belongs to the caller)."""
        self._frame_bgr = None

    def _gps(self) -> dict | None:
        gps = self.config.gps
        if not gps.enabled:
            return None
        error = self._gps_bias.value + gps.noise_sigma_m * self._gps_rng.normal(0.0, 1.0, 2)
        x, y = self.state.x_m + float(error[0]), self.state.y_m + float(error[1])
        lat, lon = self.world.lat_lon_from_xy(x, y)
        return {"x_m": x, "y_m": y, "lat_deg": lat, "lon_deg": lon}

    def _info(self) -> dict:
        s, roads = self.state, self.world.roads
        return {
            "time_s": self.time_s,
            "pose": {"x_m": s.x_m, "y_m": s.y_m, "altitude_m": s.altitude_m, "yaw_rad": s.yaw_rad,
                     "forward_mps": s.forward_mps, "right_mps": s.right_mps, "yaw_rate_rps": s.yaw_rate_rps},
            "gps": self._gps(),
            "battery_pct": self.battery_pct,
            "truth": road_truth(roads, s.x_m, s.y_m, s.yaw_rad, self.config.lookahead_limit_m),
            "route_nodes": [self.route[0].start_node(roads)] + [leg.end_node(roads) for leg in self.route],
        }

    def step(self, action):
        """Fly ``action = (forward_mps, right_mps, yaw_rate_rps)`` for one ``dt_s``.

        Reward: metres gained along the road's heading, scaled down linearly with the
        distance from its centre line (0 beyond ``max(width / 2, 2 m)``). ``terminated``
        when off every road by ``max_road_distance_m`` or the battery is empty;
        ``truncated`` at ``max_time_s``; then ``info["end_reason"]`` says which, in words
        (None while the episode goes on). Raises ValueError for a malformed action and
        RuntimeError before :meth:`reset`.
        """
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        action = np.asarray(action, dtype=float)
        if action.shape != (3,):
            raise ValueError(f"an action is (forward_mps, right_mps, yaw_rate_rps), got shape {action.shape}")
        cfg, before = self.config, self.state
        self.state = dynamics.step(cfg.dynamics, before, action, cfg.dt_s)
        self.time_s += cfg.dt_s
        self._gps_bias.step(cfg.dt_s)
        hover_pct_per_s = 100.0 / (cfg.battery.hover_minutes * 60.0)
        drain = hover_pct_per_s * (1.0 + cfg.battery.speed_drain_per_mps2 * self.state.speed_mps ** 2)
        self.battery_pct = max(0.0, self.battery_pct - drain * cfg.dt_s)
        observation, info = self._observe(), self._info()
        truth = info["truth"]
        road_heading = truth["road_heading_rad"]
        moved = np.array([self.state.x_m - before.x_m, self.state.y_m - before.y_m])
        along_m = float(moved @ [math.cos(road_heading), math.sin(road_heading)])
        band_m = max(truth["road_width_m"] / 2.0, 2.0)
        reward = along_m * max(0.0, 1.0 - abs(truth["offset_m"]) / band_m)
        off_roads = abs(truth["offset_m"]) > cfg.max_road_distance_m
        terminated = off_roads or self.battery_pct <= 0.0
        truncated = self.time_s >= cfg.max_time_s - 1e-9
        info["end_reason"] = (f"over {cfg.max_road_distance_m:.0f} m from every road" if off_roads
                              else "battery empty" if terminated
                              else f"time limit ({cfg.max_time_s:.0f} s)" if truncated else None)
        return observation, reward, terminated, truncated, info
