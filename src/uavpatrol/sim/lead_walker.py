"""A navigator who keeps ahead of a patrolling drone, so that its camera films a walker.

``simulate serve --walker`` puts one into the served camera: a flight flown with
``uavpatrol fly --record`` then holds footage ``uavpatrol label`` can label, as a real
flight behind a person walking the roads would. The walk is
:class:`uavpatrol.sim.navigator.Navigator`'s (its pursuit steering, its figure), from the
drone's start along its road and straight on at every junction where a road goes straight
on (``NavigatorConfig.straight_on`` 1), as a patrol without instructions flies; only its
clock is scaled, so that it moves at the drone's pace:
the walker's ground speed is the drone's forward speed plus ``(keep_ahead_m - ahead_m) /
catch_up_s``, clipped to ``[0, max_speed_mps]``, where ``ahead_m`` is how far ahead of the
point below the drone, along its heading, the walker is. By default it keeps 4 m behind
that point, in the lower half of the frame, as footage filmed behind a walker has it: the
labeller's training crop is the band ahead of the walker, which must fit in the frame. A
drone that hovers has a walker that stands; one that takes another branch loses it from
view. Pure numpy; metres, seconds, radians CCW from east.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.sim.navigator import Leg, Navigator, NavigatorConfig, NavigatorState
from uavpatrol.sim.roads import RoadNetwork

WALK_SUBSTEP_S = 0.1
"""Longest step [s of the walker's own clock] the walk is advanced by at once: the pursuit
steering looks 2 m ahead, so a scaled-up step is split into walker-sized ones."""


@dataclass(frozen=True)
class LeadWalkerConfig:
    """Where the walker keeps: ``keep_ahead_m`` [m] ahead of the point below the drone along
    its heading (negative: behind it), closing a gap within about ``catch_up_s`` [s], never
    faster than ``max_speed_mps`` [m/s]."""

    keep_ahead_m: float = -4.0
    catch_up_s: float = 2.0
    max_speed_mps: float = 15.0
    navigator: NavigatorConfig = NavigatorConfig(straight_on=1.0)

    def __post_init__(self):
        if not -100.0 <= self.keep_ahead_m <= 100.0:
            raise ValueError(f"the walker's place {self.keep_ahead_m} m ahead of the drone must lie in [-100, 100]")
        if not self.catch_up_s > 0:
            raise ValueError(f"catch_up_s must be positive, got {self.catch_up_s}")
        if not 0.0 < self.max_speed_mps <= 30.0:
            raise ValueError(f"the walker's top speed {self.max_speed_mps} m/s must lie in (0, 30]")


def paced_speed_mps(config: LeadWalkerConfig, ahead_m: float, drone_forward_mps: float) -> float:
    """The walker's ground speed [m/s] when it is ``ahead_m`` ahead of a drone flying forward
    at ``drone_forward_mps``."""
    wanted = drone_forward_mps + (config.keep_ahead_m - ahead_m) / config.catch_up_s
    return float(min(max(wanted, 0.0), config.max_speed_mps))


def ahead_of_m(position_m, drone_xy_m, drone_yaw_rad: float) -> float:
    """How far [m] ``position_m`` lies ahead of a drone at ``drone_xy_m`` heading ``drone_yaw_rad``."""
    d = np.asarray(position_m, float) - np.asarray(drone_xy_m, float)
    return float(d[0] * math.cos(drone_yaw_rad) + d[1] * math.sin(drone_yaw_rad))


class LeadWalker:
    """The walker on ``roads``, from ``start_arc_m`` [m] along ``start`` (the drone's start leg)."""

    def __init__(self, roads: RoadNetwork, start: Leg, start_arc_m: float, config: LeadWalkerConfig,
                 rng: np.random.Generator):
        self.config = config
        self.navigator = Navigator(roads, config.navigator, rng, start=start, start_arc_m=start_arc_m)

    @property
    def state(self) -> NavigatorState:
        return self.navigator.state

    def advance(self, dt_s: float, drone_xy_m, drone_yaw_rad: float, drone_forward_mps: float) -> NavigatorState:
        """Walk for ``dt_s`` [s] of the drone's clock at the pace of :func:`paced_speed_mps`."""
        state = self.navigator.state
        ground_mps = paced_speed_mps(self.config, ahead_of_m(state.position_m, drone_xy_m, drone_yaw_rad),
                                     drone_forward_mps)
        walk_s = dt_s * ground_mps / self.navigator.speed_mps(state.time_s)
        steps = math.ceil(walk_s / WALK_SUBSTEP_S - 1e-9)
        for _ in range(steps):
            state = self.navigator.step(walk_s / steps)
        return state
