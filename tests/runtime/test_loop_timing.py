"""The loop's timing against a camera at its own rate: every tick answers a frame when a 10
fps camera's frames come a little early or late, and a camera that stops still gets holds
at the loop's period (a real link's threads, a scripted camera)."""
import threading
import time

import numpy as np

from uavpatrol.control.config import ControllerConfig
from uavpatrol.link.base import DroneLink
from uavpatrol.messages import FrameInfo, Telemetry
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.runtime.loop import LoopConfig, RuntimeLoop
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.watchdog import WatchdogConfig


class JitteryCamera(DroneLink):
    """Frames every ``intervals_s[k % len]`` seconds in turn (after ``frames`` of them: none),
    with telemetry beside each."""

    name = "jittery"

    def __init__(self, intervals_s, frames):
        super().__init__()
        self.intervals_s, self.frames, self.sent = intervals_s, frames, 0
        self._stop = threading.Event()

    def connect(self, timeout_s=10.0):
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        image = np.zeros((100, 400, 3), np.uint8)
        due = time.monotonic()
        for k in range(self.frames):
            self._store_telemetry(Telemetry(time_s=time.monotonic(), x_m=0.0, y_m=0.0, altitude_m=60.0, yaw_rad=0.0,
                                            forward_mps=0.0, right_mps=0.0))
            self._store_frame(image)
            due += self.intervals_s[k % len(self.intervals_s)]
            if self._stop.wait(max(0.0, due - time.monotonic())):
                return
        while not self._stop.wait(0.05):  # the camera stopped; the drone still reports
            self._store_telemetry(Telemetry(time_s=time.monotonic(), x_m=0.0, y_m=0.0, altitude_m=60.0, yaw_rad=0.0,
                                            forward_mps=0.0, right_mps=0.0))

    def disconnect(self):
        self._stop.set()

    def send_velocity(self, forward_mps, right_mps, yaw_rate_rps, up_mps=0.0):
        self.sent += 1

    def return_home(self):
        pass

    def land(self):
        pass


class Straight:
    def predict(self, image_bgr, telemetry):
        return Prediction(Mixture(np.array([1.0]), np.array([0.0]), np.array([0.05])), 0.0)


def _fly(link, duration_s):
    bus = MessageBus()
    subscription = bus.subscribe(maxlen=10_000)
    loop = RuntimeLoop(link, Straight(), Pilot(ControllerConfig(), WatchdogConfig()), bus,
                       LoopConfig(duration_s=duration_s, preview_every=0))
    link.connect()
    try:
        stats = loop.run()
    finally:
        link.disconnect()
    return stats, subscription.drain()


def test_a_10_fps_camera_arriving_30_ms_early_and_late_in_turn_gets_a_frame_every_tick():
    # frames 130 ms and 70 ms apart in turn (10 fps on average): with ticks one period after
    # the last, every late frame had a frameless tick before it (a third of the ticks)
    stats, messages = _fly(JitteryCamera((0.13, 0.07), frames=1000), 3.0)
    frames = sum(isinstance(m, FrameInfo) for m in messages)
    assert frames >= 20
    assert stats["ticks"] - frames <= 2  # 0 here when the scheduler keeps up; was ~frames / 2


def test_a_camera_that_stops_still_gets_ticks_at_the_loop_rate():
    link = JitteryCamera((0.1,), frames=5)
    stats, messages = _fly(link, 2.0)
    commands = [m for m in messages if m.kind == "command"]
    after = [c for c in commands if c.time_s > 1.0]  # long after the last frame (0.5 s)
    assert all(c.source == "hold" for c in after)
    assert 7 <= len(after) <= 11  # 10 Hz: a hold every period, no busy loop
