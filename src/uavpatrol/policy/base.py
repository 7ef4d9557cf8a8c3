"""The one policy protocol: what turns a camera frame (and the drone's telemetry) into a prediction.

Implementations: :class:`uavpatrol.policy.network.ModelPolicy` (a trained network; it looks
only at the image) and the oracles of :mod:`uavpatrol.policy.oracle` (perception from the
simulator's road map). :func:`uavpatrol.policy.loading.load_policy` builds either from a
``--model`` text. Every policy returns :class:`uavpatrol.models.decode.Prediction`
(directions and translation in the conventions of :mod:`uavpatrol.geometry.conventions`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from uavpatrol.messages import Telemetry
from uavpatrol.models.decode import Prediction


class Policy(Protocol):
    name: str
    """What reports and tables call the policy."""

    def predict(self, image_bgr: np.ndarray, telemetry: Telemetry | None) -> Prediction:
        """One prediction for one (H, W, 3) uint8 BGR frame; may raise (the loop holds)."""
