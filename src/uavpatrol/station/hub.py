"""The bridge between the runtime's message bus and the browsers.

One :class:`Hub` per station, living on the server's asyncio loop:

- runtime -> pages: :meth:`Hub.attach` registers a bus callback that hands each message
  to the loop (``call_soon_threadsafe``: the 10 Hz flight loop never waits for a page);
  :class:`~uavpatrol.station.state.FlightState` folds it in and the result is broadcast.
  Camera previews are drawn with the Fig. 6 overlay in a worker thread (latest frame
  only: when drawing falls behind, older frames are skipped) and sent as binary messages.
  What became of each instruction (``instruction`` messages) goes to the mission, whose
  map markers turn active, done or missed.
- pages -> runtime: every page message is validated by
  :func:`~uavpatrol.station.protocol.parse_client_message` and handed to the
  :class:`~uavpatrol.station.session.Mission` (instructions, buttons, phrases, patrols).
- each page has a bounded outbox; a page too slow to keep up with text messages is
  disconnected (it reconnects and resyncs), frames are dropped for it instead.
"""

from __future__ import annotations

import asyncio
import base64
import logging
import threading

from starlette.websockets import WebSocket, WebSocketDisconnect

from uavpatrol.messages import Command, FrameInfo, InstructionProgress, PredictionInfo
from uavpatrol.station import auth
from uavpatrol.station.frames import FrameComposer
from uavpatrol.station.protocol import (
    CONTROL_TYPES, PROTOCOL_VERSION, ProtocolError, parse_client_message, server_message,
)
from uavpatrol.station.state import FlightState

log = logging.getLogger(__name__)

OUTBOX_MESSAGES = 512
FRAME_BACKLOG = 3
"""A page with more than this many unsent messages gets no new camera frame."""
HELLO_TIMEOUT_S = 5.0
SCORE_PERIOD_S = 0.5
SLOW_TYPES = frozenset({"patrol_start", "patrol_stop"})
"""Page messages handled in a worker thread (:meth:`Hub.handle_async`)."""


class Page:
    """One connected browser: its socket, whether it may steer, and its outbox."""

    def __init__(self, ws: WebSocket, authorised: bool):
        self.ws = ws
        self.authorised = authorised
        self.outbox: asyncio.Queue = asyncio.Queue(maxsize=OUTBOX_MESSAGES)
        self.closing = False

    def offer(self, item: str | bytes) -> bool:
        """Queue a message; False when the outbox is full."""
        if isinstance(item, bytes) and self.outbox.qsize() > FRAME_BACKLOG:
            return True
        try:
            self.outbox.put_nowait(item)
            return True
        except asyncio.QueueFull:
            return False


class Hub:
    """Fan-out of runtime messages to pages, and the gate for page input."""

    def __init__(self, policy: auth.AccessPolicy, mission, position_uncertainty_m: float = 5.0):
        self.policy = policy
        self.mission = mission
        self.position_uncertainty_m = position_uncertainty_m
        self.flight = FlightState(position_uncertainty_m)
        self.pages: set[Page] = set()
        self.loop: asyncio.AbstractEventLoop | None = None
        self.frames = FrameComposer()
        self._detach = None
        self._bus = None
        self._tasks: list = []
        self._scored_patrol = None
        self._frame_busy = threading.Lock()
        self._pending_frame = None
        mission.on_change = self._from_thread(self._mission_changed)

    # ---- runtime side -------------------------------------------------------------
    def bind_loop(self, loop: asyncio.AbstractEventLoop) -> None:
        """Called by the server once its event loop runs; attaches the bus given before."""
        self.loop = loop
        self._tasks.append(loop.create_task(self._poll_scores()))
        if self._bus is not None and self._detach is None:
            self.attach(self._bus)

    def attach_when_running(self, bus) -> None:
        """Follow ``bus`` as soon as the server's loop runs (at once if it already does)."""
        self._bus = bus
        if self.loop is not None:
            self._from_thread(self.attach)(bus)

    def _from_thread(self, fn):
        def call(*args):
            loop = self.loop
            if loop is not None and not loop.is_closed():
                loop.call_soon_threadsafe(fn, *args)
        return call

    def attach(self, bus) -> None:
        """Start following ``bus`` (a :class:`uavpatrol.runtime.bus.MessageBus`); a new
        flight replaces the previous one's track and history."""
        self.detach()
        self._bus = bus
        self.flight = FlightState(self.position_uncertainty_m)
        self.frames = FrameComposer()
        self._detach = bus.add_callback(self._from_thread(self._on_runtime_message))
        self.broadcast(server_message("reset", **self.snapshot()))

    def detach(self) -> None:
        if self._detach is not None:
            self._detach()
            self._detach = None

    def _on_runtime_message(self, message) -> None:
        view = self.flight.on_message(message)
        if view is not None:
            msg_type = view.pop("type")
            self.broadcast(server_message(msg_type, **view))
        if isinstance(message, FrameInfo) and message.jpeg_base64:
            try:
                jpeg = base64.b64decode(message.jpeg_base64, validate=True)
            except ValueError:
                log.warning("frame %d: preview is not base64; skipped", message.index)
                return
            self.frames.add_frame(message.index, message.time_s, jpeg)
        elif isinstance(message, PredictionInfo):
            self.frames.add_prediction(self.flight.prediction)
        elif isinstance(message, Command):
            self.frames.add_command(message.frame_index, message.chosen_direction)
        else:
            if isinstance(message, InstructionProgress):
                self.mission.instruction_progress(message.label, message.status)
            return
        self._compose_frame_soon()

    def _compose_frame_soon(self) -> None:
        job = self.frames.take_ready()
        if job is None or self.loop is None:
            return
        if not self._frame_busy.acquire(blocking=False):
            self._pending_frame = job
            return
        self.loop.run_in_executor(None, self._compose, job)

    def _compose(self, job) -> None:
        try:
            while job is not None:
                data = self.frames.compose(job)
                self._from_thread(self.broadcast)(data)
                job, self._pending_frame = self._pending_frame, None
        except Exception:  # noqa: BLE001 - a bad preview must not stop the stream; it is logged
            log.exception("could not draw a camera frame")
        finally:
            self._frame_busy.release()

    async def _poll_scores(self) -> None:
        """Forward a simulated patrol's direction / translation scores (truth) to the pages."""
        while True:
            await asyncio.sleep(SCORE_PERIOD_S)
            patrol = self.mission.patrol
            if patrol is None or not hasattr(patrol, "scores_since"):
                continue
            if patrol is not self._scored_patrol:
                self._scored_patrol = patrol
                self.flight.scores_seen = 0
            new = patrol.scores_since(self.flight.scores_seen)
            if new:
                self.flight.add_scores(new)
                self.broadcast(server_message("scores", values=new, mean=self.flight.mean_scores()))

    def _mission_changed(self, what: str) -> None:
        if what == "instructions":
            self.broadcast(server_message("instructions", instructions=self.mission.instruction_views()))
        elif what == "session":
            if self.mission.bus is not None and self.mission.bus is not self._bus:
                self.attach(self.mission.bus)
            self.broadcast(server_message("session", **self.mission.session_view()))
        elif what == "map":
            self.broadcast(server_message("map", map=self.mission.map_view()))

    def snapshot(self) -> dict:
        return {**self.flight.snapshot(), "instructions": self.mission.instruction_views(),
                "session": self.mission.session_view()}

    # ---- page side -------------------------------------------------------------------
    def broadcast(self, item: str | bytes) -> None:
        for page in list(self.pages):
            if not page.offer(item):
                log.warning("a page fell behind by %d messages; disconnecting it", OUTBOX_MESSAGES)
                self._close_soon(page, 1013, "too slow; reconnect to resync")

    def _close_soon(self, page: Page, code: int, reason: str) -> None:
        if page.closing:
            return
        page.closing = True
        self.pages.discard(page)
        asyncio.ensure_future(_close(page.ws, code, reason))

    def drop_all_pages(self) -> int:
        """Close every page's WebSocket from the server side (pages reconnect); returns how many."""
        pages = list(self.pages)
        for page in pages:
            self._close_soon(page, 1012, "station restarting the connection")
        return len(pages)

    async def serve(self, ws: WebSocket) -> None:
        """Handle one page's WebSocket from handshake to close."""
        if not self.policy.origin_allowed(ws.headers.get("origin"), ws.headers.get("host")):
            await ws.close(code=auth.WS_CLOSE_FORBIDDEN, reason="foreign origin")
            return
        await ws.accept()
        try:
            hello = parse_client_message(await asyncio.wait_for(ws.receive_text(), HELLO_TIMEOUT_S))
        except (ProtocolError, asyncio.TimeoutError, WebSocketDisconnect, KeyError, RuntimeError) as exc:
            await _close(ws, 1002, f"expected a hello message first ({exc.__class__.__name__})")
            return
        if hello["type"] != "hello" or hello["v"] != PROTOCOL_VERSION:
            await _close(ws, 1002, f"protocol version {PROTOCOL_VERSION} required; reload the page")
            return
        verdict = self.policy.control_verdict(hello.get("token"))
        if verdict == 403:
            await _close(ws, auth.WS_CLOSE_FORBIDDEN, "wrong token")
            return
        page = Page(ws, authorised=verdict == 0)
        page.offer(server_message("hello", token_required=self.policy.token_required,
                                  authorised=page.authorised, options=self.mission.options(),
                                  map=self.mission.map_view(), **self.snapshot()))
        self.pages.add(page)
        sender = asyncio.ensure_future(self._send_loop(page))
        try:
            await self._receive_loop(page)
        finally:
            self.pages.discard(page)
            sender.cancel()

    async def _send_loop(self, page: Page) -> None:
        try:
            while True:
                item = await page.outbox.get()
                if isinstance(item, bytes):
                    await page.ws.send_bytes(item)
                else:
                    await page.ws.send_text(item)
        except (WebSocketDisconnect, RuntimeError, OSError):
            self._close_soon(page, 1011, "send failed")

    async def _receive_loop(self, page: Page) -> None:
        while not page.closing:
            try:
                event = await page.ws.receive()
            except (WebSocketDisconnect, RuntimeError):
                return
            if event["type"] == "websocket.disconnect":
                return
            raw = event.get("text")
            if raw is None:
                page.closing = True
                await _close(page.ws, 1003, "the station accepts only text messages")
                return
            try:
                msg = parse_client_message(raw)
            except ProtocolError as exc:
                page.offer(server_message("error", message=str(exc)))
                continue
            if msg["type"] in CONTROL_TYPES and not page.authorised:
                page.closing = True
                await _close(page.ws, auth.WS_CLOSE_UNAUTHORISED, "control needs the station token")
                return
            page.offer(await self.handle_async(msg))

    async def handle_async(self, msg: dict) -> str:
        """:meth:`handle` on the event loop, except for starting and stopping a patrol (a
        world to load, threads to join: seconds), which run in a worker thread so that no
        page and no flight message waits for them."""
        if msg["type"] in SLOW_TYPES:
            return await asyncio.to_thread(self.handle, msg)
        return self.handle(msg)

    def handle(self, msg: dict) -> str:
        """Carry out one validated page message; returns the reply for that page."""
        msg_type = msg["type"]
        if msg_type == "ping":
            return server_message("pong", t_ms=msg["t_ms"])
        if msg_type == "resync":
            return server_message("reset", **self.snapshot())
        ok, text = self.mission.handle(msg)
        return server_message("reply", request=msg_type, ok=ok, message=text)


async def _close(ws: WebSocket, code: int, reason: str) -> None:
    try:
        await ws.close(code=code, reason=reason)
    except (RuntimeError, OSError):
        pass
