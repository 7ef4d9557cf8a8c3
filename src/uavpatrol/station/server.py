"""The station's ASGI app (Starlette) and how to serve it (uvicorn).

Routes
    ``/``                    the page (static/index.html); ``/static/...`` its script and style
    ``/map``                 the current map image (see :mod:`uavpatrol.station.maps`)
    ``/tiles/{z}/{x}/{y}``   a tile of the current map's offline tiles (a folder or MBTiles)
    ``/api/state``           GET: the flight snapshot as JSON (watching needs no token)
    ``/api/control``         POST: one control message, same JSON as over the WebSocket;
                             ``Authorization: Bearer TOKEN`` when a token is configured
                             (401 without, 403 wrong token or foreign origin, 400 invalid)
    ``/ws``                  the page's WebSocket (:meth:`uavpatrol.station.hub.Hub.serve`)

Every response carries a Content-Security-Policy that allows only this origin (plus the
tile server when one is configured): the page loads nothing from the internet. A request
whose ``Host`` is not the station's own address (:func:`uavpatrol.station.auth.host_allowed`)
gets 421 and a WebSocket is refused before its handshake (DNS rebinding); a control body
is refused (413) from its ``Content-Length`` before it is read, and a body without one is
read only up to :data:`MAX_CLIENT_MESSAGE_BYTES`.
"""

from __future__ import annotations

import asyncio
import json
from contextlib import asynccontextmanager
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles

from uavpatrol.station.hub import Hub
from uavpatrol.station.protocol import (
    CONTROL_TYPES, MAX_CLIENT_MESSAGE_BYTES, ProtocolError, parse_client_message,
)
from uavpatrol.station import auth

STATIC_DIR = Path(__file__).with_name("static")


def content_security_policy(tile_origin: str | None) -> str:
    img = "'self' blob: data:" + (f" {tile_origin}" if tile_origin else "")
    return ("default-src 'self'; script-src 'self'; style-src 'self'; "
            f"img-src {img}; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'")


async def _bounded_body(request: Request, max_bytes: int) -> bytes | None:
    """The request body, or None when it is longer than ``max_bytes``: judged from its
    ``Content-Length`` without reading a byte, else by reading at most ``max_bytes + 1``."""
    declared = request.headers.get("content-length")
    if declared is not None and (not declared.strip().isdigit() or int(declared) > max_bytes):
        return None
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > max_bytes:
            return None
        chunks.append(chunk)
    return b"".join(chunks)


def build_app(hub: Hub) -> Starlette:
    """The ASGI app serving ``hub``'s page, map, API and WebSocket."""

    async def index(request: Request) -> Response:
        return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-store"})

    async def map_image(request: Request) -> Response:
        view = hub.mission.map
        if view is None or view.image is None:
            return Response("no map image: the station has no world or map image loaded", 404)
        return Response(view.image, media_type=view.media_type, headers={"Cache-Control": "max-age=3600"})

    def tile(request: Request) -> Response:  # sync: Starlette runs it in a thread (file / SQLite reads)
        view = hub.mission.map
        if view is None or view.tiles is None:
            return Response("no offline tiles: the station was started without --map-tiles", 404)
        p = request.path_params
        found = view.tiles.tile(p["z"], p["x"], p["y"])
        if found is None:
            return Response(f"no tile {p['z']}/{p['x']}/{p['y']} in {view.name}", 404)
        return Response(found[0], media_type=found[1], headers={"Cache-Control": "max-age=3600"})

    async def state(request: Request) -> Response:
        return JSONResponse({"session": hub.mission.session_view(), "instructions": hub.mission.instruction_views(),
                             **hub.flight.snapshot()})

    async def control(request: Request) -> Response:
        if not hub.policy.origin_allowed(request.headers.get("origin"), request.headers.get("host")):
            return JSONResponse({"ok": False, "message": "foreign origin"}, 403)
        verdict = hub.policy.control_verdict(auth.bearer_token(request.headers.get("authorization")))
        if verdict:
            message = "control needs the station token" if verdict == 401 else "wrong token"
            return JSONResponse({"ok": False, "message": message}, verdict,
                                headers={"WWW-Authenticate": "Bearer"} if verdict == 401 else None)
        body = await _bounded_body(request, MAX_CLIENT_MESSAGE_BYTES)
        if body is None:
            return JSONResponse({"ok": False, "message": f"body larger than {MAX_CLIENT_MESSAGE_BYTES} bytes"}, 413)
        try:
            msg = parse_client_message(body)
        except ProtocolError as exc:
            return JSONResponse({"ok": False, "message": str(exc)}, 400)
        if msg["type"] not in CONTROL_TYPES:
            return JSONResponse({"ok": False, "message": f"{msg['type']} is not a control message"}, 400)
        reply = json.loads(await hub.handle_async(msg))
        return JSONResponse(reply, 200 if reply["ok"] else 409)

    @asynccontextmanager
    async def lifespan(app):
        hub.bind_loop(asyncio.get_running_loop())
        try:
            yield
        finally:
            hub.mission.shutdown()

    app = Starlette(routes=[
        Route("/", index),
        Route("/map", map_image),
        Route("/tiles/{z:int}/{x:int}/{y:int}", tile),
        Route("/api/state", state),
        Route("/api/control", control, methods=["POST"]),
        WebSocketRoute("/ws", hub.serve),
        Mount("/static", StaticFiles(directory=STATIC_DIR), name="static"),
    ], lifespan=lifespan)

    async def security_headers(scope, receive, send):
        if scope["type"] in ("http", "websocket"):
            headers = dict(scope.get("headers") or [])
            host = headers.get(b"host", b"").decode("latin-1")
            if not auth.host_allowed(host, scope.get("server")):
                if scope["type"] == "websocket":
                    await receive()  # websocket.connect; a close before accept is an HTTP 403
                    await send({"type": "websocket.close", "code": 1008})
                else:
                    await Response(f"this station does not answer for host {host[:100]!r}; open it at its own "
                                   "address (the URL it printed)", 421)(scope, receive, send)
                return
        if scope["type"] != "http":
            await app_inner(scope, receive, send)
            return
        policy = content_security_policy(hub.mission.map.tile_origin if hub.mission.map else None)

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                headers += [(b"content-security-policy", policy.encode()),
                            (b"x-content-type-options", b"nosniff"),
                            (b"referrer-policy", b"no-referrer")]
                message = {**message, "headers": headers}
            await send(message)

        await app_inner(scope, receive, send_with_headers)

    app_inner = app
    return security_headers
