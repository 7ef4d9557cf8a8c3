"""Runtime messages for the station's tests, published on a real message bus."""

from __future__ import annotations

import base64
import math

import cv2
import numpy as np

from uavpatrol.runtime.bus import MessageBus
from uavpatrol.messages import Command, FrameInfo, PredictionInfo, Status, Telemetry


def camera_jpeg(index: int) -> str:
    """A 400 x 225 test picture (a road drifting across the view), base64 JPEG."""
    image = np.full((225, 400, 3), (70, 120, 60), np.uint8)
    u = int(200 + 60 * math.sin(index / 10))
    cv2.line(image, (u, 224), (200, 0), (90, 90, 90), 40)
    ok, data = cv2.imencode(".jpg", image)
    return base64.b64encode(data.tobytes()).decode()


def publish_tick(bus: MessageBus, i: int, x_m: float, y_m: float, yaw_rad: float, with_frame: bool = True) -> None:
    """Publish one 10 Hz tick of runtime messages (frame, prediction, command, telemetry)."""
    t = 0.1 * i
    if with_frame:
        bus.publish(FrameInfo(time_s=t, index=i, capture_time_s=t, width_px=400, height_px=225, age_s=0.0,
                              jpeg_base64=camera_jpeg(i)))
        bus.publish(PredictionInfo(time_s=t + 0.005, frame_index=i, weights=(0.7, 0.3), means=(0.1 * math.sin(t), 0.6),
                                   sigma=0.05, translation=0.2 * math.cos(t), latency_ms=5.0))
        bus.publish(Command(time_s=t + 0.02, forward_mps=5.0, right_mps=0.5, yaw_rate_rps=0.1, source="policy",
                            frame_index=i, chosen_direction=0.1 * math.sin(t)))
    bus.publish(Telemetry(time_s=t, x_m=x_m, y_m=y_m, altitude_m=60.0, yaw_rad=yaw_rad, forward_mps=5.0,
                          right_mps=0.0, battery_percent=87.0, mode="OFFBOARD", armed=True, link_age_s=0.02))
    if i % 10 == 0:
        bus.publish(Status(time_s=t, state="flying", controller_state="patrolling", link="test bus", ticks=i))
