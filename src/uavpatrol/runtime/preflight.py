"""What ``uavpatrol fly`` checks before the drone arms, so that nothing it could have known
on the ground ends a flight in the air: the policy answers a test frame with finite
numbers, the flight log opens, the link reports a position and the camera delivers a frame.
Each check raises :class:`~uavpatrol.errors.UserError` saying what failed and what to do.
"""

from __future__ import annotations

import time

import numpy as np

from uavpatrol.control.safety import is_finite_prediction
from uavpatrol.errors import UserError
from uavpatrol.link.base import DroneLink
from uavpatrol.messages import Telemetry

TEST_FRAME_SHAPE = (540, 960, 3)
"""(H, W, 3) of the mid-grey BGR frame the policy is tried on [px]."""
POLL_S = 0.02


def check_policy(policy) -> None:
    """UserError unless ``policy`` answers a mid-grey test frame (at local (0, 0), heading
    east) with a prediction whose numbers are all finite and whose weights sum above 0."""
    frame = np.full(TEST_FRAME_SHAPE, 128, np.uint8)
    telemetry = Telemetry(time_s=0.0, x_m=0.0, y_m=0.0, altitude_m=60.0, yaw_rad=0.0, forward_mps=0.0,
                          right_mps=0.0)
    try:
        prediction = policy.predict(frame, telemetry)
    except Exception as exc:  # noqa: BLE001 - whatever the model raises, it must not fly
        raise UserError(f"the model failed on a test frame before take-off ({type(exc).__name__}: {exc}); "
                        "check --model (a RUN folder, .pt or .onnx this version of uavpatrol wrote)") from exc
    if not is_finite_prediction(prediction):
        raise UserError("the model answered a test frame with non-finite numbers (NaN or infinity), so it could "
                        "only ever hold the drone; nothing was armed: retrain or re-export the model")
    if not float(np.sum(prediction.mixture.weights)) > 0.0:
        raise UserError("the model answered a test frame with mixture weights summing to 0; nothing was armed: "
                        "retrain or re-export the model")


def wait_telemetry(link: DroneLink, timeout_s: float) -> Telemetry:
    """The link's first telemetry, waiting ``timeout_s`` [s] at most; UserError when none came."""
    deadline = time.monotonic() + timeout_s
    while (first := link.telemetry()) is None:
        if time.monotonic() > deadline:
            raise UserError(f"{link.name} sent no position telemetry within {timeout_s:.0f} s; nothing was armed: "
                            "check that the autopilot has a position estimate (GPS) and streams it")
        time.sleep(POLL_S)
    return first


def wait_frame(link: DroneLink, timeout_s: float, video: str | None) -> None:
    """Wait ``timeout_s`` [s] at most for the link's first camera frame; UserError when none came."""
    if link.wait_frame(-1, time.monotonic() + timeout_s) is None:
        source = f"video {video}" if video else link.name
        raise UserError(f"no camera frame from {source} within {timeout_s:.0f} s; nothing was armed: check --video "
                        "(rtsp://, http://...mjpg, udp://, a camera index or a file) and that it plays")
