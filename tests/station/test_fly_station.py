"""`uavpatrol fly` with its ground station: two real processes (`simulate-serve` and `fly
--link sim`), the station on the runtime's own bus, watched in real chromium."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from uavpatrol.runtime.flightlog import LOG_PREVIEW_PERIOD_S, read_flight_log
from uavpatrol.messages import Command, FrameInfo, InstructionProgress, Operator, Status

WORLD = "0"
TOKEN = "fly-token-0123456789"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _default_sigint():
    # A shell starts background jobs with SIGINT ignored, and Python then never raises
    # KeyboardInterrupt: give the child the terminal's default, as a user's Ctrl-C has.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def uavpatrol(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "uavpatrol.cli.main", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=_default_sigint, **kwargs)


def wait_for_line(process, pattern: str, timeout_s: float) -> re.Match:
    """The first stdout line of ``process`` matching ``pattern`` (fails on exit or timeout)."""
    deadline = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            pytest.fail(f"process ended before printing {pattern!r}: {''.join(seen)}")
        seen.append(line)
        match = re.search(pattern, line)
        if match:
            return match
    pytest.fail(f"no line matching {pattern!r} within {timeout_s} s: {''.join(seen)}")


@pytest.fixture
def simulator():
    port = free_port()
    process = uavpatrol("simulate-serve", "--world", WORLD, "--port", str(port), "--mavlink", "off",
                        "--dji-port", "-1", "--video-port", "-1", "--duration", "150")
    wait_for_line(process, r"^sim protocol", 60)
    yield port
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=20)


def frames_and_time(page) -> tuple[int, float]:
    return page.evaluate("[window.station.metrics.frames, performance.now()]")


def test_fly_serves_its_station_with_the_drone_moving_and_the_camera_updating(page, simulator, tmp_path,
                                                                              artifacts):
    instructions = tmp_path / "instructions.json"
    instructions.write_text(json.dumps([{"turn_deg": 90, "label": "left at the first crossing"}]))
    fly = uavpatrol("fly", "--link", f"sim:127.0.0.1:{simulator}", "--model", "oracle", "--world", WORLD,
                    "--duration", "60", "--station-port", "0", "--station-token", TOKEN,
                    "--instructions", str(instructions), "--log", str(tmp_path / "flight.jsonl"),
                    env={**os.environ, "PYTHONFAULTHANDLER": "1"})
    try:
        url = wait_for_line(fly, r"ground station on (http://127\.0\.0\.1:\d+/)  \(control needs the token\)",
                            60).group(1)
        page.goto(url + "#token=" + TOKEN)
        page.wait_for_function("window.station.state.authorised === true")
        page.wait_for_function("window.station.track.size > 20", timeout=60_000)
        first = page.evaluate("window.station.state.telemetry")
        # the drone moves on the map: 4 m from where it was (0.5 s at cruise; as long as the
        # loaded machine takes, which is not what this checks)
        page.wait_for_function(f"Math.hypot(window.station.state.telemetry.x_m - {first['x_m']}, "
                               f"window.station.state.telemetry.y_m - {first['y_m']}) > 4", timeout=60_000)
        assert page.evaluate("window.station.state.telemetry.link") == "ok"

        page.wait_for_function("window.station.metrics.frames > 10")
        frames0, t0 = frames_and_time(page)
        # the camera view keeps updating (its frame rate depends on the machine: printed)
        page.wait_for_function(f"window.station.metrics.frames >= {frames0 + 20}", timeout=60_000)
        frames1, t1 = frames_and_time(page)
        fps = (frames1 - frames0) / ((t1 - t0) / 1000)
        assert page.evaluate("window.station.state.command.source") == "policy"
        page.screenshot(path=str(artifacts / "fly_station.png"))
        print(f"fly + station: camera view {fps:.1f} fps over {(t1 - t0) / 1000:.1f} s")
    finally:
        fly.send_signal(signal.SIGINT)      # Ctrl-C: the drone holds, the flight ends
        try:
            out, _ = fly.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            # Seen once in six full-suite runs: dump every thread's stack (faulthandler) so
            # that the hang can be found, then fail.
            fly.send_signal(signal.SIGABRT)
            out, _ = fly.communicate(timeout=20)
            pytest.fail(f"fly did not end within 60 s of Ctrl-C; its threads:\n{out[-6000:]}")
    assert fly.returncode == 0, out
    assert f"interrupted: the drone was told to hold; log {tmp_path / 'flight.jsonl'}" in out, out
    messages = read_flight_log(tmp_path / "flight.jsonl")[1]
    # the instruction's progress, the status naming it and the choice it made, as messages
    progress = [(m.instruction_id, m.status, m.label) for m in messages if isinstance(m, InstructionProgress)]
    assert progress[:2] == [(1, "queued", "left at the first crossing"), (1, "active", "left at the first crossing")]
    assert next(m for m in messages if isinstance(m, Status)).instruction == "left at the first crossing"
    steered = [m for m in messages if isinstance(m, Command) and m.instruction_id == 1]
    assert steered and all(m.chosen_direction is not None for m in steered)
    # every frame carried a preview for the page (the page counted 31 or more above, so the log
    # holds at least as many); the log kept two a second of them
    frames = [m for m in messages if isinstance(m, FrameInfo)]
    assert len(frames) >= 31 and frames[0].jpeg_base64 is not None
    kept = np.array([f.time_s for f in frames if f.jpeg_base64 is not None])
    assert np.diff(kept).min() >= LOG_PREVIEW_PERIOD_S and len(kept) >= len(frames) / 6


def test_fly_refuses_an_open_station_without_a_token_before_it_flies():
    result = subprocess.run([sys.executable, "-m", "uavpatrol.cli.main", "fly", "--link", "sim:127.0.0.1:9",
                             "--model", "oracle", "--station-host", "0.0.0.0"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert "refusing to bind the ground station to 0.0.0.0 without a token" in result.stderr
    short = subprocess.run([sys.executable, "-m", "uavpatrol.cli.main", "fly", "--link", "sim:127.0.0.1:9",
                            "--model", "oracle", "--station-token", "short"],
                           capture_output=True, text=True, timeout=60)
    assert short.returncode == 2 and "the station token must have 12..256 characters, got 5" in short.stderr


def test_fly_started_in_the_background_ends_cleanly_on_sigterm(simulator, tmp_path):
    # as `cmd &` starts it: SIGINT ignored, so only SIGTERM can end the flight
    fly = subprocess.Popen(
        [sys.executable, "-m", "uavpatrol.cli.main", "fly", "--link", f"sim:127.0.0.1:{simulator}", "--model",
         "oracle", "--world", WORLD, "--duration", "60", "--log", str(tmp_path / "flight.jsonl")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        wait_for_line(fly, r"^flying oracle over ", 180)  # imports and the world, on a loaded machine
        deadline = time.monotonic() + 30
        log = tmp_path / "flight.jsonl"
        while not log.exists() or len(read_flight_log(log)[1]) < 20:
            assert time.monotonic() < deadline, "no flight messages within 30 s"
            time.sleep(0.2)
        started = time.monotonic()
        fly.send_signal(signal.SIGTERM)
        out, _ = fly.communicate(timeout=30)
    finally:
        fly.kill()
    assert fly.returncode == 0, out
    assert f"interrupted: the drone was told to hold; log {tmp_path / 'flight.jsonl'}" in out, out
    assert time.monotonic() - started < 20      # ended on the signal, not on --duration 60 s
    # the log was closed whole (every line reads back) and ends with the operator's stop
    messages = read_flight_log(tmp_path / "flight.jsonl")[1]
    assert len(messages) >= 20
    assert isinstance(messages[-1], Operator) and messages[-1].action == "stop"
    assert messages[-1].time_s >= max(m.time_s for m in messages[:-1])
