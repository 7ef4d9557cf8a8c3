"""The page against a real server: an external flight on the message bus, reconnection,
a 30-minute track, and the token rules (HTTP and WebSocket)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest

from uavpatrol.runtime.bus import MessageBus
from uavpatrol.station.auth import WS_CLOSE_FORBIDDEN, WS_CLOSE_UNAUTHORISED
from uavpatrol.station.launch import StationConfig, build_station, start_station_thread
from uavpatrol.station.protocol import PROTOCOL_VERSION

from station_feed import publish_tick

TOKEN = "field-token-0123456789"


def stream(bus, seconds, start=0, stop_event=None):
    """Publish a circling flight at 10 Hz in real time, in a thread."""
    def run():
        for i in range(start, start + int(seconds * 10)):
            if stop_event is not None and stop_event.is_set():
                return
            a = i * 0.01
            publish_tick(bus, i, 80 * math.cos(a), 80 * math.sin(a), math.atan2(math.cos(a), -math.sin(a)))
            time.sleep(0.1)
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def wait_for(page, expression, timeout_s=10.0):
    page.wait_for_function(expression, timeout=timeout_s * 1000)


def test_page_shows_an_external_flight_and_its_newest_camera_frame(page, external_station, artifacts):
    station, bus = external_station
    page.goto(station.url)
    wait_for(page, "window.station.state.authorised === true")
    thread = stream(bus, 4.0)
    thread.join()
    # the page shows the frames as fast as it decodes them and always ends on the newest
    # (its frame rate, which depends on the machine, is a benchmark, not asserted here)
    wait_for(page, "window.station.metrics.lastFrameIndex === 39")
    shown = page.evaluate("window.station.metrics.frames")
    fps = page.evaluate("(() => { const t = window.station.metrics.frameTimes;"
                        " return (t.length - 1) / ((t[t.length - 1] - t[0]) / 1000); })()")
    print(f"camera view: {shown} of 40 frames shown, {fps:.1f} fps")
    assert 2 <= shown <= 40
    assert page.text_content("#camera-fps").endswith(" fps")
    tel = page.evaluate("window.station.state.telemetry")
    assert tel["x_m"] == pytest.approx(80 * math.cos(0.39), abs=1e-6)
    assert page.evaluate("window.station.track.size") == 40
    assert "command (policy): forward 5.0 m/s" in page.text_content("#command")
    assert page.text_content("#st-state") == "flying / patrolling"
    assert page.text_content("#drone-link") == "drone: ok"
    assert page.text_content("#st-battery") == "87 %"
    assert page.evaluate("window.station.history.length") == 40
    # the chart plots the direction the controller chose (the feed's command), frame by frame
    assert page.evaluate("window.station.history[39]") == [round(0.1 * 39 + 0.005, 2), round(0.1 * math.sin(3.9), 4), round(0.2 * math.cos(3.9), 4)]
    assert page.evaluate("window.station.state.command.chosen_direction") == pytest.approx(0.1 * math.sin(3.9))
    page.screenshot(path=str(artifacts / "external_flight.png"))


def test_a_dropped_websocket_reconnects_and_resyncs(page, external_station, artifacts):
    station, bus = external_station
    page.goto(station.url)
    wait_for(page, "window.station.metrics.connects === 1")
    for i in range(30):
        publish_tick(bus, i, i * 2.0, 0.0, 0.0, with_frame=False)
    wait_for(page, "window.station.track.size === 30")
    assert station.call(station.hub.drop_all_pages) == 1
    wait_for(page, "window.station.ws === null || window.station.metrics.connects === 2")
    for i in range(30, 40):   # published while the page is away: it must get them from the resync
        publish_tick(bus, i, i * 2.0, 0.0, 0.0, with_frame=False)
    wait_for(page, "window.station.metrics.connects === 2", timeout_s=5)
    wait_for(page, "window.station.track.size === 40")
    assert page.evaluate("window.station.state.telemetry.x_m") == 78.0
    assert page.text_content("#station-link") == "station: connected"
    page.screenshot(path=str(artifacts / "reconnected.png"))


def test_30_minute_track_answers_every_input(page, external_station, artifacts):
    station, bus = external_station
    n = 18_000   # 30 minutes at 10 Hz: a lawn-mower pattern over 1.5 km x 1.2 km
    for i in range(n):
        row, col = divmod(i, 600)
        x = col * 2.5 if row % 2 == 0 else (599 - col) * 2.5
        publish_tick(bus, i, x, row * 40.0, 0.0 if row % 2 == 0 else math.pi, with_frame=False)
    page.goto(station.url)      # the page gets the whole track in its resync
    wait_for(page, f"window.station.track.size === {n}", timeout_s=20)
    stop = threading.Event()
    stream(bus, 30, start=n, stop_event=stop)           # the flight goes on meanwhile
    page.uncheck("#follow")
    latencies = []
    box = page.locator("#map-overlay").bounding_box()
    for k in range(12):
        page.mouse.move(box["x"] + 200 + 30 * k, box["y"] + 300)
        page.mouse.wheel(0, -120 if k % 2 == 0 else 120)      # zoom: the whole track is redrawn
        page.wait_for_timeout(60)
    for k in range(8):                                          # place instructions by clicking
        page.mouse.click(box["x"] + 150 + 60 * k, box["y"] + 200)
        page.wait_for_timeout(60)
    page.wait_for_timeout(300)
    stop.set()
    latencies = page.evaluate("window.station.metrics.inputLatencies")
    assert len(latencies) == 12 + 2 * 8     # wheel events, then pointer down + up per click: each drawn
    # how fast (the input-to-screen latency) depends on the machine: printed, a benchmark
    print(f"input-to-screen over {len(latencies)} inputs with a {n}-point track: "
          f"median {sorted(latencies)[len(latencies) // 2]:.1f} ms, max {max(latencies):.1f} ms")
    assert page.evaluate("window.station.track.size") >= n  # nothing of the track dropped
    assert page.evaluate("window.station.state.instructions.length") == 8
    page.screenshot(path=str(artifacts / "track_30min.png"))


def _post(url, body, token=None, origin=None):
    request = urllib.request.Request(url + "api/control", data=json.dumps(body).encode(), method="POST",
                                     headers={"Content-Type": "application/json"})
    if token:
        request.add_header("Authorization", f"Bearer {token}")
    if origin:
        request.add_header("Origin", origin)
    try:
        with urllib.request.urlopen(request, timeout=5) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


def _ws_close_code(url, messages, origin=None):
    """Connect a plain WebSocket client, send ``messages``, return the close code (or the
    HTTP status when the handshake itself is refused)."""
    from websockets.exceptions import ConnectionClosed, InvalidStatus
    from websockets.sync.client import connect

    ws_url = url.replace("http://", "ws://") + "ws"
    try:
        ws = connect(ws_url, origin=origin, open_timeout=5)
    except InvalidStatus as refused:
        return refused.response.status_code
    with ws:
        try:
            for msg in messages:
                ws.send(json.dumps(msg))
                reply = json.loads(ws.recv(timeout=5))
                assert reply["v"] == PROTOCOL_VERSION
            while True:
                ws.recv(timeout=5)
        except ConnectionClosed as closed:
            return closed.rcvd.code if closed.rcvd else None
    return None


def test_token_rules_over_http_websocket_and_page(browser, artifacts):
    bus = MessageBus()
    hub = build_station(StationConfig(host="127.0.0.1", port=0, token=TOKEN), bus=bus)
    station = start_station_thread(hub, port=0)
    try:
        with urllib.request.urlopen(station.url, timeout=5) as response:
            policy = response.headers["Content-Security-Policy"]
        assert "default-src 'self'" in policy and "script-src 'self'" in policy and "http" not in policy
        button = {"type": "button", "name": "stop"}
        assert _post(station.url, button)[0] == 401
        assert _post(station.url, button, token="wrong-token-000000")[0] == 403
        assert _post(station.url, button, token=TOKEN, origin="http://evil.example")[0] == 403
        status, reply = _post(station.url, button, token=TOKEN)
        assert (status, reply["ok"], reply["message"]) == (200, True, "stop: holding position")
        assert [m.action for m in bus.take_operator()] == ["stop"]
        status, reply = _post(station.url, {"type": "button", "name": "launch"}, token=TOKEN)
        assert status == 400 and "not one of" in reply["message"]

        hello = {"type": "hello", "v": PROTOCOL_VERSION}
        assert _ws_close_code(station.url, [hello, button]) == WS_CLOSE_UNAUTHORISED
        assert _ws_close_code(station.url, [{**hello, "token": "wrong-token-000000"}]) == WS_CLOSE_FORBIDDEN
        assert _ws_close_code(station.url, [hello], origin="http://evil.example") == 403
        assert bus.take_operator() == []

        context = browser.new_context(viewport={"width": 1400, "height": 900}, bypass_csp=True)
        page = context.new_page()
        page.goto(station.url)
        page.wait_for_function("window.station.metrics.connects === 1")
        assert page.evaluate("window.station.state.authorised") is False
        assert page.is_visible("#token-form")
        page.click("[data-button=stop]")
        assert "control needs the station token" in page.text_content("#reply")
        page.screenshot(path=str(artifacts / "token_needed.png"))
        page.fill("#token", TOKEN)
        page.click("#token-form button")
        page.wait_for_function("window.station.state.authorised === true")
        page.click("[data-button=stop]")
        page.wait_for_function("document.querySelector('#reply').textContent === 'stop: holding position'")
        assert [m.action for m in bus.take_operator()] == ["stop"]
        context.close()
    finally:
        station.stop()


def test_cli_refuses_to_bind_off_loopback_without_a_token():
    result = subprocess.run([sys.executable, "-m", "uavpatrol.cli.main", "station", "--host", "0.0.0.0"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert "refusing to bind the ground station to 0.0.0.0 without a token" in result.stderr
