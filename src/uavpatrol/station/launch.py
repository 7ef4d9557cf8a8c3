"""Putting a station together: its map, its mission, its hub, and a server to run it.

:func:`build_station` is what ``uavpatrol station`` runs; :func:`start_station_thread`
serves a station in a background thread, for ``uavpatrol fly`` (which hands over the
runtime's message bus) and for tests (real sockets on loopback, a free port);
:func:`live_preview` is the loop config a flight with a station attached runs.
"""

from __future__ import annotations

import asyncio
import errno
import os
import socket
import threading
import time
from dataclasses import dataclass, field, replace

from uavpatrol.errors import UserError
from uavpatrol.station import auth
from uavpatrol.station.hub import Hub
from uavpatrol.station.maps import MapView
from uavpatrol.station.protocol import MAX_CLIENT_MESSAGE_BYTES
from uavpatrol.station.server import build_app
from uavpatrol.station.session import Mission

STARTUP_TIMEOUT_S = 15.0
PREVIEW_WIDTH_PX = 400
"""Width [px] of the camera previews a station is sent: the network view's width."""


@dataclass(frozen=True)
class StationConfig:
    """``host``/``port`` to bind (port 0 = any free port), the optional ``token``, the
    radius [m] of the drone's position-uncertainty circle, the worlds and models the page
    offers for simulated patrols."""

    host: str = "127.0.0.1"
    port: int = 8765
    token: str | None = None
    position_uncertainty_m: float = 5.0
    worlds: tuple = (0,)
    models: tuple = ("oracle",)

    def __post_init__(self):
        auth.check_bind(self.host, self.token)
        if not 0 <= self.port <= 65535:
            raise UserError(f"port {self.port} is outside 0..65535; pass another --port")
        if not 0 <= self.position_uncertainty_m <= 10_000:
            raise UserError(f"position uncertainty {self.position_uncertainty_m} m is outside 0..10000 m")


def build_station(config: StationConfig, map_view: MapView | None = None, bus=None, patrol_starter=None) -> Hub:
    """The hub of a station following ``bus`` (an external flight) and/or able to start
    simulated patrols with ``patrol_starter``."""
    mission = Mission(map_view=map_view, bus=bus, patrol_starter=patrol_starter,
                      worlds=config.worlds, models=config.models)
    hub = Hub(auth.AccessPolicy(config.host, config.port, config.token), mission, config.position_uncertainty_m)
    if bus is not None:
        hub.attach_when_running(bus)
    return hub


def live_preview(loop_config):
    """``loop_config`` (a :class:`uavpatrol.runtime.loop.LoopConfig`) with a camera preview on
    every frame, :data:`PREVIEW_WIDTH_PX` wide: the page's camera view then runs at the loop's
    10 Hz instead of the default 2 Hz of the flight log's previews."""
    return replace(loop_config, preview_every=1, preview_width_px=PREVIEW_WIDTH_PX)


def _uvicorn_server(hub: Hub, host: str, port: int):
    import uvicorn

    config = uvicorn.Config(build_app(hub), host=host, port=port, log_level="warning", ws="websockets-sansio",
                            ws_max_size=MAX_CLIENT_MESSAGE_BYTES, lifespan="on")
    return uvicorn.Server(config)


def listening_socket(host: str, port: int, token: str | None = None) -> socket.socket:
    """A TCP socket listening on ``host:port`` (port 0: a free one, ``getsockname()[1]`` says
    which), after :func:`auth.check_bind`; UserError, one line, for a port in use or an address
    this machine does not have."""
    auth.check_bind(host, token)
    try:
        return socket.create_server((host, port), family=socket.AF_INET6 if ":" in host else socket.AF_INET,
                                    backlog=128)
    except OSError as exc:
        reason = os.strerror(exc.errno) if exc.errno else str(exc)
        raise UserError(f"cannot listen on {host}:{port} ({reason}); pick another --port"
                        + (" or stop what holds it" if exc.errno == errno.EADDRINUSE else "")) from exc


def serve_forever(hub: Hub, host: str, port: int) -> None:
    """Serve on ``host:port`` until interrupted (blocking); UserError (one line) if it cannot listen there."""
    serve_socket(hub, listening_socket(host, port, hub.policy.token))


def serve_socket(hub: Hub, sock: socket.socket) -> None:
    """Serve on the listening socket ``sock`` (:func:`listening_socket`) until interrupted (blocking)."""
    host, port = sock.getsockname()[:2]
    _uvicorn_server(hub, host, port).run(sockets=[sock])


@dataclass
class StationThread:
    """A station served in a background thread; ``url`` is where its page lives."""

    hub: Hub
    server: object
    thread: threading.Thread
    host: str
    port: int
    extra: dict = field(default_factory=dict)

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def call(self, fn, *args, timeout_s: float = 10.0):
        """Run ``fn(*args)`` on the server's event loop and return its result."""
        async def run():
            return fn(*args)
        return asyncio.run_coroutine_threadsafe(run(), self.hub.loop).result(timeout_s)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10.0)


def start_station_thread(hub: Hub, host: str = "127.0.0.1", port: int = 0) -> StationThread:
    """Serve ``hub`` in a daemon thread; returns once it listens (port 0: a free port is chosen).

    Raises UserError if the server does not come up within STARTUP_TIMEOUT_S seconds.
    """
    auth.check_bind(host, hub.policy.token)
    server = _uvicorn_server(hub, host, port)
    thread = threading.Thread(target=server.run, name="station-server", daemon=True)
    thread.start()
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise UserError(f"the ground station did not start on {host}:{port}; is the port free?")
        time.sleep(0.02)
    bound_port = server.servers[0].sockets[0].getsockname()[1]
    return StationThread(hub, server, thread, host, bound_port)
