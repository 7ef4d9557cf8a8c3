"""A simulated patrol started, steered and stopped from the page (real simulator server,
sim link, runtime loop, controller and oracle policy; real chromium)."""

from __future__ import annotations

import math
import time

import pytest

from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.sim.env import road_truth
from uavpatrol.station.launch import StationConfig, build_station, start_station_thread
from uavpatrol.station.simulated import SimulatedPatrols

WORLD = 3


@pytest.fixture(scope="module")
def patrols():
    return SimulatedPatrols(models=("oracle",), worlds=(WORLD,), map_size_px=1024)


@pytest.fixture
def sim_station(patrols):
    hub = build_station(StationConfig(port=0, worlds=(WORLD,), models=("oracle",)),
                        map_view=patrols.map_of(WORLD), patrol_starter=patrols.start)
    station = start_station_thread(hub, port=0)
    yield station
    station.call(hub.mission.shutdown)
    station.stop()


def telemetry(page):
    return page.evaluate("window.station.state.telemetry")


def mean_of_last_fixes(page, count=10):
    """Mean (x, y) [m] of the last ``count`` positions on the page's track."""
    xy = page.evaluate(f"Array.from(window.station.track.xy.slice(2 * (window.station.track.size - {count}),"
                       " 2 * window.station.track.size))")
    return sum(xy[0::2]) / count, sum(xy[1::2]) / count


def click_world(page, x_m, y_m):
    sx, sy = page.evaluate(f"toScreen({x_m}, {y_m})")
    box = page.locator("#map-overlay").bounding_box()
    page.mouse.click(box["x"] + sx, box["y"] + sy)


def test_start_steer_at_a_crossing_and_stop_a_patrol(page, sim_station, patrols, artifacts):
    page.goto(sim_station.url)
    page.wait_for_function("window.station.state.authorised === true && window.station.state.map.kind === 'image'")
    page.fill("#patrol-world", str(WORLD))
    page.fill("#patrol-altitude", "60")
    page.click("#patrol-start")
    page.wait_for_function("window.station.state.session.running === true", timeout=60_000)
    page.wait_for_function("window.station.track.size > 20", timeout=20_000)
    first = telemetry(page)
    page.wait_for_timeout(2000)
    moved = telemetry(page)
    assert math.dist((first["x_m"], first["y_m"]), (moved["x_m"], moved["y_m"])) > 4.0
    page.wait_for_function("window.station.metrics.frames > 20")
    page.screenshot(path=str(artifacts / "patrol_started.png"))

    # The crossing ahead and the branch to ask for: the one most to the left (or right).
    roads = patrols.world(WORLD).roads
    crossing = road_truth(roads, moved["x_m"], moved["y_m"], moved["yaw_rad"], 3000.0)["next_intersection"]
    assert crossing is not None and crossing["kind"] == "junction"
    arrival = math.atan2(crossing["y_m"] - moved["y_m"], crossing["x_m"] - moved["x_m"])
    turns = {h: float(wrap_angle_rad(h - arrival)) for h in crossing["branch_headings_rad"]}
    target, turn = max(turns.items(), key=lambda kv: abs(kv[1]))
    kind = "left" if turn > 0 else "right"
    page.uncheck("#follow")
    page.check(f"input[name=place-kind][value={kind}]")
    page.fill("#place-radius", "40")
    click_world(page, crossing["x_m"], crossing["y_m"])
    page.wait_for_function("window.station.state.instructions.length === 1 && window.station.state.instructions[0].id === 1")
    placed = page.evaluate("window.station.state.instructions[0]")
    assert math.dist((placed["x_m"], placed["y_m"]), (crossing["x_m"], crossing["y_m"])) < 3.0
    page.check("#follow")
    page.wait_for_function("window.station.state.instructions[0].status === 'done'",
                           timeout=1000 * (crossing["distance_m"] / 2.0 + 30))
    after = telemetry(page)
    assert abs(float(wrap_angle_rad(after["yaw_rad"] - target))) < math.radians(25)
    page.screenshot(path=str(artifacts / "patrol_turned.png"))

    page.click("[data-button=stop]")
    page.wait_for_function("window.station.state.command && window.station.state.command.source === 'stop'")
    page.wait_for_timeout(1500)               # braking
    held = mean_of_last_fixes(page)
    page.wait_for_timeout(2000)
    still = mean_of_last_fixes(page)
    # GPS noise moves the reported position; a second of fixes averages it out (flying on
    # would have covered 8 m or more in these 2 s)
    assert math.dist(held, still) < 1.5
    assert telemetry(page)["ground_speed_mps"] < 0.3
    assert page.text_content("#reply") == "stop: holding position"
    page.screenshot(path=str(artifacts / "patrol_stopped.png"))

    page.click("#patrol-stop")
    page.wait_for_function("window.station.state.session.running === false", timeout=15_000)
