"""Policies: what turns a camera frame (and the drone's telemetry) into a prediction.

- :class:`ModelPolicy` (:mod:`uavpatrol.models.flight_prediction`, the same class the
  simulator patrols fly): a trained network through :class:`uavpatrol.models.predictor.Predictor`
  (a RUN folder, a ``.pt`` checkpoint or an ``.onnx`` file), with the road-edge refinement
  of :mod:`uavpatrol.models.road_edges` when given one (``runtime.flight.load_policy``
  gives it unless ``--no-edge-refinement``); it looks only at the image.
- :class:`TelemetryOraclePolicy`: perfect road perception for the simulator
  (:mod:`uavpatrol.control.oracle`, from the world's road map) at the pose the drone
  REPORTS in its telemetry, so it flies over any link. It needs no model and is the
  reference the links are compared with before a trained model exists.

Both return :class:`uavpatrol.models.decode.Prediction` (directions and translation in the
conventions of :mod:`uavpatrol.geometry.conventions`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from uavpatrol.models.decode import Prediction
from uavpatrol.messages import Telemetry


class Policy(Protocol):
    def predict(self, image_bgr: np.ndarray, telemetry: Telemetry | None) -> Prediction:
        """One prediction for one (H, W, 3) uint8 BGR frame; may raise (the loop holds)."""


class TelemetryOraclePolicy:
    """The controller engineer's :class:`uavpatrol.control.oracle.OraclePolicy` fed with the
    pose the drone REPORTS (its telemetry), so the oracle flies over any link."""

    def __init__(self, oracle):
        self.oracle = oracle

    def predict(self, image_bgr: np.ndarray, telemetry: Telemetry | None) -> Prediction:
        if telemetry is None:
            raise ValueError("the oracle policy needs the drone's telemetry (position and heading)")
        return self.oracle.predict(telemetry.x_m, telemetry.y_m, telemetry.yaw_rad)
