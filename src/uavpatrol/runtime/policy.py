"""Policies: what turns a camera frame (and the drone's telemetry) into a prediction.

- :class:`ModelPolicy`: a trained network through :class:`uavpatrol.models.predictor.Predictor`
  (a RUN folder, a ``.pt`` checkpoint or an ``.onnx`` file); it looks only at the image.
- :class:`OraclePolicy`: perfect road perception for the simulator, from the world's road
  map and the pose the drone REPORTS (its telemetry, so it flies over any link): the road
  under the bottom of the network's view gives the translation, the road a look-ahead
  distance further gives the direction, as a one-component mixture. It needs no model and
  is the reference the links are compared with before a trained model exists.

Both return :class:`uavpatrol.models.decode.Prediction` (directions and translation in the
conventions of :mod:`uavpatrol.geometry.conventions`).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, ground_from_image, project_ground_points
from uavpatrol.geometry.conventions import direction_from_displacement, translation_from_column, wrap_angle_rad
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import DEFAULT_SIGMA, Mixture
from uavpatrol.runtime.messages import Telemetry
from uavpatrol.sim.roads import RoadNetwork


class Policy(Protocol):
    def predict(self, image_bgr: np.ndarray, telemetry: Telemetry | None) -> Prediction:
        """One prediction for one (H, W, 3) uint8 BGR frame; may raise (the loop holds)."""


class ModelPolicy:
    """A trained model; ``predictor`` is a :class:`uavpatrol.models.predictor.Predictor`."""

    def __init__(self, predictor):
        self.predictor = predictor

    def predict(self, image_bgr: np.ndarray, telemetry: Telemetry | None) -> Prediction:
        return self.predictor.predict_frames([image_bgr])[0]


class OraclePolicy:
    """Exact road direction / translation from the map and the reported pose.

    ``hfov_deg`` and ``pitch_from_nadir_rad`` describe the drone's camera (the simulator's);
    ``look_ahead_m`` [m] is how far along the road the direction looks (default: the
    ground distance from the bottom of the view to the image centre, at least 10 m).
    """

    def __init__(self, roads: RoadNetwork, hfov_deg: float, pitch_from_nadir_rad: float = 0.0,
                 look_ahead_m: float | None = None, sigma: float = DEFAULT_SIGMA):
        if look_ahead_m is not None and not look_ahead_m > 0:
            raise ValueError(f"look-ahead {look_ahead_m} m must be positive")
        self.roads, self.hfov_deg, self.pitch_rad = roads, hfov_deg, pitch_from_nadir_rad
        self.look_ahead_m, self.sigma = look_ahead_m, sigma

    def predict(self, image_bgr: np.ndarray, telemetry: Telemetry | None) -> Prediction:
        if telemetry is None:
            raise ValueError("the oracle policy needs the drone's telemetry (position and heading)")
        height, width = image_bgr.shape[:2]
        intrinsics = CameraIntrinsics.from_hfov(width, height, self.hfov_deg)
        pose = CameraPose(telemetry.x_m, telemetry.y_m, max(telemetry.altitude_m, 1.0),
                          float(wrap_angle_rad(telemetry.yaw_rad)), self.pitch_rad)
        to_ground = ground_from_image(intrinsics, pose)
        bottom, centre = apply_homography(to_ground, np.array([[intrinsics.cx_px, height - 1.0],
                                                               [intrinsics.cx_px, intrinsics.cy_px]]))
        near = self.roads.nearest(bottom)
        forward = abs(float(wrap_angle_rad(near.heading_rad - pose.yaw_rad))) <= math.pi / 2
        look = self.look_ahead_m or max(10.0, float(np.linalg.norm(centre - bottom)))
        ahead, _ = self.roads.point_at(near.road_id, near.arc_m + (look if forward else -look))
        (u0, v0), (u1, v1) = project_ground_points(intrinsics, pose, np.array([near.point_m, ahead]))
        if math.hypot(u1 - u0, v1 - v0) < 1e-6:  # at the end of a dead end: straight on
            direction = 0.0
        else:
            direction = float(direction_from_displacement(u1 - u0, v1 - v0))
        translation = float(np.clip(translation_from_column(u0, width), -1.0, 1.0))
        return Prediction(Mixture(np.array([1.0]), np.array([direction]), self.sigma), translation)
