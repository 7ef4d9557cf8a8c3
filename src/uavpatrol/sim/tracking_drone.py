"""The drone filming the navigator: a realistic, imperfect follow-me tracker. Pure numpy.

Like a commercial drone's built-in tracking, it tries to hold the navigator at a target
point low in the frame (by default centred, 75 % down) so that the road ahead is in
view, with its heading along the walk. It is imperfect in the ways the paper's footage
is: first-order lag on position and on yaw (so the heading lags in turns), a slow drift
of the yaw away from the walk (an Ornstein-Uhlenbeck offset, clipped to
``max_yaw_offset_rad``) and of the target point, small white noise and an altitude
jitter. Together they give observation angles of up to about +-30 deg to the road.
The ``perfect`` tracker holds the target point and the walking heading exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, ground_from_image
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.navigator import NavigatorState


@dataclass(frozen=True)
class TrackerConfig:
    """The tracker's behaviour. Lengths [m], angles [rad], times [s], image fractions [0, 1]."""

    altitude_m: float = 60.0
    pitch_from_nadir_rad: float = 0.0
    perfect: bool = False
    target_col_frac: float = 0.5
    target_row_frac: float = 0.75
    position_time_constant_s: float = 1.5
    yaw_time_constant_s: tuple[float, float] = (1.0, 3.0)
    """Range of the yaw lag's time constant; one value is drawn per walk."""
    yaw_drift_rad: float = math.radians(15.0)
    """Standard deviation of the slow yaw offset from the walking heading."""
    yaw_drift_time_s: float = 8.0
    max_yaw_offset_rad: float = math.radians(30.0)
    target_drift_frac: tuple[float, float] = (0.05, 0.03)
    """Standard deviation of the target point's slow drift (of the width, of the height)."""
    target_drift_time_s: float = 6.0
    altitude_jitter_m: float = 0.3
    altitude_jitter_time_s: float = 4.0
    position_noise_m: float = 0.005
    yaw_noise_rad: float = math.radians(0.03)

    def __post_init__(self):
        if not self.altitude_m > 1.0:
            raise ValueError(f"altitude must be above 1 m, got {self.altitude_m}")
        if not 0.0 <= self.pitch_from_nadir_rad <= math.radians(45.0):
            raise ValueError(f"camera pitch must lie in 0..45 deg from nadir, got "
                             f"{math.degrees(self.pitch_from_nadir_rad):.1f}")
        if not (0.05 <= self.target_col_frac <= 0.95 and 0.05 <= self.target_row_frac <= 0.95):
            raise ValueError("the target point must lie inside the frame (fractions in 0.05..0.95)")
        if not (self.position_time_constant_s > 0 and 0 < self.yaw_time_constant_s[0] <= self.yaw_time_constant_s[1]):
            raise ValueError("tracker time constants must be positive (yaw range increasing)")
        if min(self.yaw_drift_time_s, self.target_drift_time_s, self.altitude_jitter_time_s) <= 0:
            raise ValueError("drift time constants must be positive")
        if min(self.yaw_drift_rad, self.max_yaw_offset_rad, *self.target_drift_frac, self.altitude_jitter_m,
               self.position_noise_m, self.yaw_noise_rad) < 0:
            raise ValueError("drift and noise magnitudes must be >= 0")


LOOSE_TRACKING = dict(target_drift_frac=(0.2, 0.03), yaw_drift_rad=math.radians(25.0),
                      max_yaw_offset_rad=math.radians(40.0))
"""A loose camera operator (:class:`TrackerConfig` overrides): the navigator wanders across
the frame (target point SD 20 % of the width, against 5 %) and the heading drifts up to
40 deg off the walk. Such footage shows the road off to one side and at an angle, as a
patrolling drone sees it after drifting, which close tracking rarely does."""


class OrnsteinUhlenbeck:
    """A mean-reverting random walk with stationary standard deviation ``sigma``, exactly discretised."""

    def __init__(self, sigma: float, time_constant_s: float, rng: np.random.Generator, size: int = 1):
        self.sigma, self.time_constant_s, self._rng = sigma, time_constant_s, rng
        self.value = rng.normal(0.0, 1.0, size) * sigma

    def step(self, dt_s: float) -> np.ndarray:
        keep = math.exp(-dt_s / self.time_constant_s)
        self.value = keep * self.value + self.sigma * math.sqrt(1.0 - keep * keep) * self._rng.normal(
            0.0, 1.0, self.value.shape)
        return self.value


class TrackingDrone:
    """Follows a navigator; :attr:`pose` is the camera pose of the current frame."""

    def __init__(self, intrinsics: CameraIntrinsics, config: TrackerConfig, rng: np.random.Generator,
                 navigator: NavigatorState):
        self.intrinsics, self.config, self._rng = intrinsics, config, rng
        self._yaw_tau_s = float(rng.uniform(*config.yaw_time_constant_s))
        self._yaw_offset = OrnsteinUhlenbeck(config.yaw_drift_rad, config.yaw_drift_time_s, rng)
        self._target_drift = OrnsteinUhlenbeck(1.0, config.target_drift_time_s, rng, size=2)
        self._altitude_jitter = OrnsteinUhlenbeck(config.altitude_jitter_m, config.altitude_jitter_time_s, rng)
        if config.perfect:
            self.pose = self.aligned_pose(navigator, navigator.heading_rad, config.altitude_m)
        else:
            yaw = navigator.heading_rad + self._clipped_yaw_offset()
            self.pose = self.aligned_pose(navigator, yaw, self._altitude(), self._target_px())

    def _clipped_yaw_offset(self) -> float:
        limit = self.config.max_yaw_offset_rad
        return float(np.clip(self._yaw_offset.value[0], -limit, limit))

    def _altitude(self) -> float:
        return self.config.altitude_m + float(self._altitude_jitter.value[0])

    def _target_px(self) -> tuple[float, float]:
        w, h = self.intrinsics.width_px, self.intrinsics.height_px
        col = self.config.target_col_frac + self.config.target_drift_frac[0] * self._target_drift.value[0]
        row = self.config.target_row_frac + self.config.target_drift_frac[1] * self._target_drift.value[1]
        return float(np.clip(col, 0.05, 0.95)) * (w - 1), float(np.clip(row, 0.05, 0.95)) * (h - 1)

    def aligned_pose(self, navigator: NavigatorState, yaw_rad: float, altitude_m: float,
                     target_px: tuple[float, float] | None = None) -> CameraPose:
        """The pose at ``yaw_rad`` and ``altitude_m`` that shows the navigator exactly at ``target_px``."""
        if target_px is None:
            target_px = (self.config.target_col_frac * (self.intrinsics.width_px - 1),
                         self.config.target_row_frac * (self.intrinsics.height_px - 1))
        at_origin = CameraPose(0.0, 0.0, altitude_m, yaw_rad, self.config.pitch_from_nadir_rad)
        seen = apply_homography(ground_from_image(self.intrinsics, at_origin), np.asarray(target_px, float))
        position = navigator.position_m - seen
        return CameraPose(float(position[0]), float(position[1]), altitude_m, float(wrap_angle_rad(yaw_rad)),
                          self.config.pitch_from_nadir_rad)

    def step(self, navigator: NavigatorState, dt_s: float) -> CameraPose:
        """Move for ``dt_s`` seconds towards the pose that frames ``navigator``; returns the new pose."""
        cfg = self.config
        if cfg.perfect:
            self.pose = self.aligned_pose(navigator, navigator.heading_rad, cfg.altitude_m)
            return self.pose
        self._yaw_offset.step(dt_s)
        self._target_drift.step(dt_s)
        self._altitude_jitter.step(dt_s)
        yaw_target = navigator.heading_rad + self._clipped_yaw_offset()
        yaw_gain = 1.0 - math.exp(-dt_s / self._yaw_tau_s)
        yaw = self.pose.yaw_rad + yaw_gain * float(wrap_angle_rad(yaw_target - self.pose.yaw_rad))
        yaw += cfg.yaw_noise_rad * self._rng.normal()
        altitude = self._altitude()
        wanted = self.aligned_pose(navigator, yaw, altitude, self._target_px())
        position_gain = 1.0 - math.exp(-dt_s / cfg.position_time_constant_s)
        here = np.array([self.pose.x_m, self.pose.y_m])
        position = here + position_gain * (np.array([wanted.x_m, wanted.y_m]) - here)
        position += cfg.position_noise_m * self._rng.normal(0.0, 1.0, 2)
        self.pose = CameraPose(float(position[0]), float(position[1]), altitude, float(wrap_angle_rad(yaw)),
                               cfg.pitch_from_nadir_rad)
        return self.pose
