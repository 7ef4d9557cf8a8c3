"""The oracle: predictions made from simulator truth, the upper bound of any policy. Pure.

In place of the paper's human pilot, the oracle knows the road network and the drone's
TRUE pose. Away from junctions it aims at the centre-line point ``lookahead_m`` ahead
along the road in the direction the drone faces (pure pursuit, through bends). Within
``branch_view_m`` of a junction it shows, like a pilot looking at the crossing, every
road leaving it (except those behind the drone) at that road's heading relative to the
drone. Each becomes one certain mixture component (weight 1), and the
road's lateral offset becomes the translation. The same
:class:`~uavpatrol.control.controller.PatrolController` flies these predictions, so the
oracle differs from a network only in what it perceives, never in how it decides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.geometry.conventions import DIRECTION_FULL_SCALE_RAD, wrap_angle_rad
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import DEFAULT_SIGMA, Mixture
from uavpatrol.sim.roads import Branch, RoadNetwork

BEHIND_RAD = math.radians(120)
"""A junction's road heading more than this from the drone's heading lies behind; not shown."""
BRANCH_HEADING_M = 15.0
"""A branch's heading is measured over its first metres."""


@dataclass(frozen=True)
class OracleConfig:
    lookahead_m: float = 20.0
    """How far ahead along the road [m] the oracle aims."""
    branch_view_m: float = 10.0
    """Distance [m] to a junction ahead from which its roads are shown instead of the road."""
    translation_scale_m: float = 6.0
    """Road offset [m] that reads as translation 1 (full lateral speed)."""
    sigma: float = DEFAULT_SIGMA

    def __post_init__(self):
        if min(self.lookahead_m, self.branch_view_m, self.translation_scale_m, self.sigma) <= 0:
            raise ValueError("oracle lookahead, branch view, translation scale and sigma must be positive")


class OraclePolicy:
    """Truth -> :class:`Prediction`, for a drone at a true pose over ``roads``."""

    name = "oracle"

    def __init__(self, roads: RoadNetwork, config: OracleConfig | None = None):
        self.roads = roads
        self.config = config or OracleConfig()
        self._junctions = np.array(roads.junctions(), int)
        self._junction_xy = np.array([roads.nodes[n] for n in self._junctions]).reshape(-1, 2)

    def predict(self, x_m: float, y_m: float, yaw_rad: float) -> Prediction:
        """The truth seen from the drone at (``x_m``, ``y_m``) [m] facing ``yaw_rad``."""
        position = np.array([x_m, y_m], float)
        nearest = self.roads.nearest(position)
        forward = abs(float(wrap_angle_rad(nearest.heading_rad - yaw_rad))) <= math.pi / 2
        # offset_m > 0: the drone is right of the road's start -> end direction
        road_to_right_m = -nearest.offset_m if forward else nearest.offset_m
        headings = self._junction_roads(position, yaw_rad) or [
            self._pursuit(nearest.road_id, nearest.arc_m, forward, position)]
        angles = np.array([float(wrap_angle_rad(h - yaw_rad)) for h in headings])
        means = np.clip(angles / DIRECTION_FULL_SCALE_RAD, -0.98, 0.98)
        translation = float(np.clip(road_to_right_m / self.config.translation_scale_m, -1.0, 1.0))
        return Prediction(Mixture(np.ones(len(means)), means, self.config.sigma), translation)

    def _junction_roads(self, position: np.ndarray, yaw_rad: float) -> list[float]:
        """Headings [rad] of the roads leaving a junction within ``branch_view_m``, bar those behind."""
        if not len(self._junctions):
            return []
        distances = np.linalg.norm(self._junction_xy - position, axis=1)
        k = int(np.argmin(distances))
        if distances[k] > self.config.branch_view_m:
            return []
        headings = [self._branch_heading(b) for b in self.roads.branches(int(self._junctions[k]))]
        return [h for h in headings if abs(float(wrap_angle_rad(h - yaw_rad))) <= BEHIND_RAD]

    def _pursuit(self, road_id: int, arc_m: float, forward: bool, position: np.ndarray) -> float:
        """Bearing [rad] of the centre-line point ``lookahead_m`` ahead (through bends; a junction
        or dead end on the way is aimed at itself)."""
        left = self.config.lookahead_m
        for _ in range(8):  # a chain of bends this long never fits in a look-ahead
            road = self.roads.road(road_id)
            remaining = road.length_m - arc_m if forward else arc_m
            if left <= remaining:
                target, _ = self.roads.point_at(road_id, arc_m + (left if forward else -left))
                break
            node = road.end_node if forward else road.start_node
            target = self.roads.nodes[node]
            if self.roads.degree(node) != 2:
                break
            left -= remaining
            way = next(b for b in self.roads.branches(node) if not (b.road_id == road_id and b.from_start != forward))
            road_id, forward = way.road_id, way.from_start
            arc_m = 0.0 if forward else self.roads.road(road_id).length_m
        return math.atan2(target[1] - position[1], target[0] - position[0])

    def _branch_heading(self, branch: Branch) -> float:
        road = self.roads.road(branch.road_id)
        pts = road.points_m if branch.from_start else road.points_m[::-1]
        dist = np.linalg.norm(pts - pts[0], axis=1)
        beyond = np.nonzero(dist >= BRANCH_HEADING_M)[0]
        target = pts[beyond[0]] if len(beyond) else pts[-1]
        return math.atan2(target[1] - pts[0][1], target[0] - pts[0][0])


class TelemetryOraclePolicy:
    """The oracle at the pose the drone REPORTS (its telemetry), so it flies over any link:
    the reference a link is checked with before a trained model exists."""

    name = "oracle"

    def __init__(self, oracle: OraclePolicy):
        self.oracle = oracle

    def predict(self, image_bgr: np.ndarray, telemetry=None) -> Prediction:
        if telemetry is None:
            raise ValueError("the oracle policy needs the drone's telemetry (position and heading)")
        return self.oracle.predict(telemetry.x_m, telemetry.y_m, telemetry.yaw_rad)


class TruthPolicy:
    """Perfect perception in the simulator: the oracle at the camera's TRUE pose, read from
    the env it flies in (:meth:`fly_in`), not from the noisy telemetry; a bench's ceiling."""

    name = "oracle"

    def __init__(self, oracle: OraclePolicy):
        self.oracle = oracle
        self.env = None

    def fly_in(self, env) -> None:
        """Read the true pose from ``env`` (a :class:`uavpatrol.sim.env.PatrolEnv`) from now on."""
        self.env = env

    def predict(self, image_bgr: np.ndarray, telemetry=None) -> Prediction:
        if self.env is None:
            raise RuntimeError("the truth oracle flies only in a simulator patrol (run_patrol gives it the env)")
        pose = self.env.pose
        return self.oracle.predict(pose.x_m, pose.y_m, pose.yaw_rad)
