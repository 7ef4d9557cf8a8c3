"""Shared fixtures of the station's end-to-end tests: a real server on a free loopback
port, Debian's chromium driven by Playwright, screenshots under test-artifacts/station/."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from uavpatrol.runtime.bus import MessageBus
from uavpatrol.station.launch import StationConfig, build_station, start_station_thread

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "station"


@pytest.fixture(scope="session")
def browser():
    if shutil.which(CHROMIUM) is None:
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (.ci/run does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture
def page(browser):
    # bypass_csp only lets the test evaluate its predicates; the page itself needs no eval
    context = browser.new_context(viewport={"width": 1400, "height": 900}, bypass_csp=True)
    pg = context.new_page()
    errors = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    yield pg
    context.close()
    assert errors == [], f"the page raised: {errors}"


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture
def external_station():
    """A station following an external flight: returns (StationThread, MessageBus)."""
    bus = MessageBus()
    hub = build_station(StationConfig(port=0), bus=bus)
    station = start_station_thread(hub, port=0)
    yield station, bus
    station.stop()
