"""The simulator env as the drone link of a patrol: what lets a patrol fly the flight's loop.

A simulator patrol (:mod:`uavpatrol.patrol.runner`) runs the same
:class:`~uavpatrol.runtime.loop.RuntimeLoop` tick, :class:`~uavpatrol.runtime.pilot.Pilot`
and policy as ``uavpatrol fly``; only the link differs. :class:`EnvLink` is that link: it
holds the env's latest frame and telemetry, stamped with the simulator's clock (the
:meth:`clock` the loop is given), and keeps the command the loop sends, which the patrol
then flies for one env step. Nothing here decides anything.

Telemetry carries what a drone reports: the noisy GPS fix (the true position when the env's
GPS noise is off), the heading, the body velocities, the altitude and the battery. The
truth stays with the env (for the patrol's scores and the oracle's ceiling).
"""

from __future__ import annotations

import numpy as np

from uavpatrol.link.base import CameraFrame, DroneLink
from uavpatrol.messages import Telemetry
from uavpatrol.sim.env import PatrolEnv

SIMULATOR_MODE = "simulator"


class EnvLink(DroneLink):
    """A :class:`~uavpatrol.link.base.DroneLink` over a :class:`~uavpatrol.sim.env.PatrolEnv`
    that the patrol steps; times [s] are the env's ``time_s``."""

    name = "simulator"

    def __init__(self, env: PatrolEnv):
        if env.config.observation_order != "bgr":
            raise ValueError("a patrol's policy takes BGR frames: build its env with "
                             'EnvConfig(observation_order="bgr")')
        super().__init__()
        self.env = env
        self.expected_telemetry_period_s = env.config.dt_s
        self.command: tuple[float, float, float] = (0.0, 0.0, 0.0)
        """The latest velocity setpoint sent: ``(forward_mps, right_mps, yaw_rate_rps)``."""
        self.handed_over: str | None = None
        """``return`` or ``land`` once the loop handed the drone to its autopilot."""

    def clock(self) -> float:
        """The simulator's time [s] (the loop's clock for this link)."""
        return float(self.env.time_s)

    def observe(self, frame_bgr: np.ndarray, info: dict) -> CameraFrame:
        """Take the env's frame and the drone's report after a reset or a step."""
        now = float(info["time_s"])
        pose, gps = info["pose"], info["gps"]
        telemetry = Telemetry(
            time_s=now, x_m=pose["x_m"] if gps is None else gps["x_m"], y_m=pose["y_m"] if gps is None else gps["y_m"],
            altitude_m=pose["altitude_m"], yaw_rad=pose["yaw_rad"], forward_mps=pose["forward_mps"],
            right_mps=pose["right_mps"], lat_deg=None if gps is None else gps["lat_deg"],
            lon_deg=None if gps is None else gps["lon_deg"], battery_percent=info["battery_pct"],
            mode=SIMULATOR_MODE, armed=True)
        with self._frame_event:
            frame = CameraFrame(frame_bgr, self._frame_count, now, now)
            self._frame_count += 1
            self._frame = frame
            self._telemetry = telemetry
            self._last_heard_s = now
            self._frame_event.notify_all()
        return frame

    def connect(self, timeout_s: float = 10.0) -> None:
        """Nothing to open: the env is in the same process."""

    def disconnect(self) -> None:
        """Nothing to close."""

    def send_velocity(self, forward_mps: float, right_mps: float, yaw_rate_rps: float, up_mps: float = 0.0) -> None:
        self.command = (float(forward_mps), float(right_mps), float(yaw_rate_rps))

    def return_home(self) -> None:
        self.handed_over = "return"
        self.command = (0.0, 0.0, 0.0)

    def land(self) -> None:
        self.handed_over = "land"
        self.command = (0.0, 0.0, 0.0)
