"""Shared pieces of the link tests: one world, a simulator server in a thread, a flight
helper flying the oracle over any link, and the invariants every flight must keep."""
import bisect
import contextlib
import math
import socket
import threading

import torch

from uavpatrol.control.config import ControllerConfig
from uavpatrol.policy.oracle import OraclePolicy
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.runtime.flightlog import flight_header
from uavpatrol.runtime.loop import LoopConfig, RuntimeLoop
from uavpatrol.messages import Command, FrameInfo
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.policy.oracle import TelemetryOraclePolicy
from uavpatrol.runtime.replay import replay_messages
from uavpatrol.runtime.watchdog import WatchdogConfig

torch.set_num_threads(1)


def free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def sim_server(world, seed=0, **config):
    """A SimServer on loopback (noise-free GPS) stepping in a thread; closed on exit."""
    from uavpatrol.sim.env import EnvConfig, GpsConfig, PatrolEnv
    from uavpatrol.sim.server import ServeConfig, SimServer

    defaults = dict(sim_port=0, mavlink=None)
    server = SimServer(PatrolEnv(world, EnvConfig(gps=GpsConfig(enabled=False), observation_order="bgr")),
                       ServeConfig(**{**defaults, **config}), seed=seed)
    server.open()
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        yield server
    finally:
        server.stop()
        thread.join(5.0)
        server.close()


class Flight:
    """The oracle flown over ``link`` for ``duration_s``; every message is kept."""

    def __init__(self, link, world, duration_s, watchdog=WatchdogConfig(failsafe_after_s=30.0)):
        self.link, self.bus = link, MessageBus()
        self.subscription = self.bus.subscribe(maxlen=100_000)
        telemetry = link.telemetry()
        home = (telemetry.x_m, telemetry.y_m) if telemetry else (0.0, 0.0)
        self.controller = ControllerConfig()
        self.pilot = Pilot(self.controller, watchdog, link.expected_telemetry_period_s, home)
        self.header = flight_header(link.name, self.controller, watchdog, link.expected_telemetry_period_s, home, ())
        self.loop = RuntimeLoop(link, TelemetryOraclePolicy(OraclePolicy(world.roads)), self.pilot, self.bus,
                                LoopConfig(duration_s=duration_s, preview_every=0))
        self.stats = None
        self.messages = []

    def run(self):
        self.stats = self.loop.run()
        self.messages = self.subscription.drain()
        return self

    def start(self):
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()
        return self

    def join(self):
        self.thread.join(60.0)
        return self

    def of(self, kind):
        return [m for m in self.messages if m.kind == kind]

    def faults(self, kind):
        return [m for m in self.of("fault") if m.fault == kind]


def check_flight(flight: Flight) -> None:
    """Every command within the limits; no policy command on a frame older than 300 ms;
    at most two commands per control period (also while the link is down); the log replays
    to the same commands."""
    limits = flight.controller
    frames = {m.index: m for m in flight.messages if isinstance(m, FrameInfo)}
    commands = [m for m in flight.messages if isinstance(m, Command)]
    assert commands, "the loop sent no command"
    for c in commands:
        assert all(math.isfinite(v) for v in (c.forward_mps, c.right_mps, c.yaw_rate_rps))
        assert abs(c.forward_mps) <= limits.max_forward_mps
        assert abs(c.right_mps) <= limits.max_lateral_mps
        assert abs(c.yaw_rate_rps) <= limits.max_yaw_rate_rps
        if c.source == "policy":
            assert c.time_s - frames[c.frame_index].capture_time_s <= 0.3
    times = sorted(c.time_s for c in commands)
    busiest = max(bisect.bisect_right(times, t + 1.0) - i for i, t in enumerate(times))
    # a tick at most every half period (a new frame), never a busy loop of holds
    assert busiest <= 2 * limits.rate_hz + 1, f"{busiest} commands within one second"
    replay = replay_messages(flight.header, flight.messages)
    assert replay.commands == len(commands) and replay.identical, replay.diffs[:3]
