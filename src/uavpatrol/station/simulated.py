"""Simulated patrols started from the page: the simulator, the runtime loop, the station.

A patrol flies exactly the code path of ``uavpatrol fly --link sim``: the simulator server
(:mod:`uavpatrol.sim.server`) runs in this process on a free loopback port, a
:class:`~uavpatrol.link.sim.SimLink` connects to it over TCP, and a
:class:`~uavpatrol.runtime.loop.RuntimeLoop` flies policy + controller at 10 Hz in a
background thread, publishing to a fresh :class:`~uavpatrol.runtime.bus.MessageBus` the hub
follows. The loop sends a camera preview with every frame (the page's >= 10 fps view).

Models (:func:`uavpatrol.policy.loading.load_policy`): ``oracle``
(:class:`~uavpatrol.policy.oracle.OraclePolicy` at the reported pose, perception from
simulator truth) or a RUN folder / ``.pt`` / ``.onnx`` file through
:class:`~uavpatrol.policy.network.ModelPolicy`.

What became of each map instruction reaches the page like every other runtime message:
the loop publishes ``instruction`` messages on the patrol's bus, which the hub follows.

Over a road file (a real extract) the patrol flies a planned route, as ``uavpatrol
patrol bench`` plans one (:func:`uavpatrol.patrol.bench.file_route`: 1 km with 3 junction
instructions, or the longest of 900-500 m the file holds): the drone starts at the route's
start, the route's instructions are flown beside the page's, and :func:`route_view` (the
route's line and its instruction points) goes to the page with the patrol's session. A
procedural world's patrol starts on a random road and flies the page's instructions only.
"""

from __future__ import annotations

import collections
import math
import threading
from dataclasses import dataclass

from uavpatrol.control.config import ControllerConfig
from uavpatrol.errors import UserError
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.runtime.loop import LoopConfig, RuntimeLoop
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.watchdog import WatchdogConfig
from uavpatrol.station.launch import live_preview
from uavpatrol.station.maps import MapView, map_from_world

MAP_SIZE_PX = 2048
ROUTE_VIEW_STEP_M = 4.0
"""Spacing [m] of the route line sent to the page (1 km: 250 points)."""
MAX_CACHED_WORLDS = 4
"""Worlds (and their maps) kept loaded at once; the least recently used goes first."""


@dataclass
class SimulatedPatrol:
    """One running patrol: its bus, its thread, what it flies."""

    bus: MessageBus
    loop: RuntimeLoop
    thread: threading.Thread
    server: object
    server_thread: threading.Thread
    link: object
    title: str
    world: object
    map: MapView | None = None
    route: dict | None = None
    """:func:`route_view` of the planned route, None when the patrol flies none."""

    @property
    def running(self) -> bool:
        return self.thread.is_alive()

    def stop(self) -> None:
        """End the loop (the drone is left holding), then the link and the simulator."""
        self.loop.stop()
        self.thread.join(timeout=5.0)
        self.link.disconnect()
        self.server.close()
        self.server_thread.join(timeout=5.0)

    def scores_since(self, count: int) -> list[list[float]]:
        """The simulator's (direction, translation) scores in [0, 1] of the true pose, one per
        10 Hz step flown, from step ``count`` on."""
        return [[round(d, 4), round(t, 4)] for d, t in self.server.scores[count:]]

    def describe(self) -> dict:
        return {"title": self.title, **({"route": self.route} if self.route is not None else {})}


def route_view(route, roads) -> dict:
    """The page's form of a planned route (:class:`uavpatrol.patrol.route.Route`): ``line``
    [[x_m, y_m], ...] every :data:`ROUTE_VIEW_STEP_M` from start to end (both kept), rounded
    to 0.1 m; ``instructions`` its map instructions in order (``x_m``, ``y_m``, ``radius_m``,
    ``yaw_deg`` of the branch to take, CCW from east, ``label``); ``length_m``."""
    from uavpatrol.patrol.route import resample

    line = resample(route.polyline(roads), ROUTE_VIEW_STEP_M)
    return {
        "line": [[round(float(x), 1), round(float(y), 1)] for x, y in line],
        "instructions": [{"x_m": round(float(i.point_m[0]), 1), "y_m": round(float(i.point_m[1]), 1),
                          "radius_m": None if i.radius_m is None else float(i.radius_m),
                          "yaw_deg": None if i.yaw_rad is None else round(math.degrees(i.yaw_rad), 1),
                          "label": i.label} for i in route.instructions],
        "length_m": round(float(route.length_m), 1),
    }


class SimulatedPatrols:
    """Starts simulated patrols for the page over the ``worlds`` it was given (seeds or road
    files; no other is ever opened); at most :data:`MAX_CACHED_WORLDS` stay loaded."""

    def __init__(self, models: tuple = ("oracle",), worlds: tuple = (0,), map_size_px: int = MAP_SIZE_PX,
                 seed: int = 0):
        self.models = tuple(models)
        self.worlds = tuple(worlds)
        self.seed = seed
        """Seeds the simulator: start road, GPS noise, camera effects."""
        self.map_size_px = map_size_px
        self._loaded: collections.OrderedDict = collections.OrderedDict()
        """spec -> (world, map view), most recently used last."""
        self._revision = 0
        self._lock = threading.Lock()

    def _load(self, spec):
        from uavpatrol.sim.world import load_world

        if spec not in self.worlds:
            raise ValueError(f"world {str(spec)[:60]!r} is not offered by this station; choose one of "
                             f"{', '.join(map(str, self.worlds))}")
        with self._lock:
            if spec in self._loaded:
                self._loaded.move_to_end(spec)
                return self._loaded[spec]
            world = load_world(spec)
            self._revision += 1
            entry = (world, map_from_world(world, revision=self._revision, max_size_px=self.map_size_px))
            self._loaded[spec] = entry
            while len(self._loaded) > MAX_CACHED_WORLDS:
                self._loaded.popitem(last=False)
            return entry

    def world(self, spec):
        """World ``spec`` (one of :attr:`worlds`); ValueError for another, UserError if it cannot load."""
        return self._load(spec)[0]

    def map_of(self, spec) -> MapView:
        """The top-down map of world ``spec`` (one of :attr:`worlds`); ValueError for another,
        UserError if it cannot load."""
        return self._load(spec)[1]

    def policy(self, model: str, world):
        """The policy named ``model``, as ``uavpatrol fly`` loads it (one ONNX thread: the
        station shares the machine). ValueError if this station does not offer it."""
        from uavpatrol.policy.loading import load_policy

        if model not in self.models:
            raise ValueError(f"model {model!r} is not offered by this station; choose one of {', '.join(self.models)}")
        return load_policy(model, world, intra_op_threads=1)

    def start(self, world, model: str, altitude_m: float, instructions: list) -> SimulatedPatrol:
        """Fly ``model`` over ``world`` at ``altitude_m`` [m] with the mission's map
        ``instructions``. ValueError (shown to the user) for an unknown world or model."""
        from uavpatrol.link.sim import SimLink
        from uavpatrol.patrol.bench import file_route
        from uavpatrol.sim.env import EnvConfig, PatrolEnv, StartPose
        from uavpatrol.sim.server import ServeConfig, SimServer

        try:
            world_obj = self.world(world)
            map_view = self.map_of(world)
            route = file_route(world_obj, self.seed) if world_obj.seed is None else None
        except UserError as exc:
            raise ValueError(str(exc)) from exc
        start_pose = None
        if route is not None:
            start_pose = StartPose(road_id=route.legs[0][0], heading_rad=route.start_yaw_rad, arc_m=route.start_arc_m)
            instructions = list(instructions) + list(route.instructions)
        env = PatrolEnv(world_obj, EnvConfig(altitude_m=altitude_m, observation_order="bgr"))
        policy = self.policy(model, world_obj)
        server = SimServer(env, ServeConfig(host="127.0.0.1", sim_port=0, mavlink=None), seed=self.seed,
                           start_pose=start_pose)
        server.open()
        server_thread = threading.Thread(target=server.run, name="simulated-drone", daemon=True)
        server_thread.start()
        link = SimLink("127.0.0.1", server.sim_server.port)
        try:
            link.connect(timeout_s=10.0)
            link.arm_and_takeoff(altitude_m)
        except Exception:
            link.disconnect()
            server.close()
            raise
        bus = MessageBus()
        home_m = (float(env.state.x_m), float(env.state.y_m))
        pilot = Pilot(ControllerConfig(), WatchdogConfig(), telemetry_period_s=link.expected_telemetry_period_s,
                      home_m=home_m, instructions=list(instructions))
        loop = RuntimeLoop(link, policy, pilot, bus, live_preview(LoopConfig()))
        thread = threading.Thread(target=loop.run, name="simulated-patrol", daemon=True)
        thread.start()
        title = f"world {world_obj.name}, model {model}, {altitude_m:.0f} m"
        if route is not None:
            title += f", route {route.length_m:.0f} m with {len(route.instructions)} instructions"
        return SimulatedPatrol(bus, loop, thread, server, server_thread, link, title, world_obj, map_view,
                               None if route is None else route_view(route, world_obj.roads))
