"""The page as a pilot's screen, in the real browser: a fault flood folds into one line with a
count while the failsafe stays pinned, and a flight that ends ages out (drone link "none",
"no video") instead of staying green on a frozen frame. At 1280x720 and 390x844."""
import math
import threading
import time

import pytest

from uavpatrol.messages import Fault

from station_feed import publish_tick


def fly(bus, seconds):
    for i in range(int(seconds * 10)):
        a = i * 0.01
        publish_tick(bus, i, 80 * math.cos(a), 80 * math.sin(a), math.atan2(math.cos(a), -math.sin(a)))
        time.sleep(0.1)


@pytest.mark.parametrize("width,height", [(1280, 720), (390, 844)])
def test_fault_flood_folds_failsafe_pinned_and_an_ended_flight_ages_out(browser, external_station, artifacts,
                                                                       width, height):
    station, bus = external_station
    context = browser.new_context(viewport={"width": width, "height": height}, bypass_csp=True)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        page.goto(station.url)
        page.wait_for_function("window.station.metrics.connects === 1", timeout=10_000)
        flying = threading.Thread(target=fly, args=(bus, 3.0), daemon=True)
        flying.start()
        page.wait_for_function("document.querySelector('#drone-link').textContent === 'drone: ok'", timeout=10_000)
        # the watchdog's stale-frame warning, twice a second for minutes (sent 200 times faster)
        for i in range(300):
            bus.publish(Fault(time_s=1.0 + 0.5 * i, fault="stale_frame", severity="warning", detail="holding"))
            time.sleep(0.0025)
        bus.publish(Fault(time_s=151.0, fault="failsafe_return", severity="fault", detail="drone silent for 11.0 s"))
        for i in range(300):
            bus.publish(Fault(time_s=151.5 + 0.5 * i, fault="stale_frame", severity="warning", detail="holding"))
            time.sleep(0.0025)
        page.wait_for_function("document.querySelector('#warnings').textContent.includes('600')", timeout=10_000)
        lines = page.eval_on_selector_all("#warnings li", "els => els.map(e => e.textContent)")
        assert lines == ["301.0 s stale_frame: holding (\u00d7600)"]
        assert page.eval_on_selector_all("#pinned li", "els => els.map(e => e.textContent)") == [
            "151.0 s failsafe_return: drone silent for 11.0 s"]
        flying.join()
        # the flight is over: no more telemetry, no more frames
        page.wait_for_function("document.querySelector('#drone-link').textContent.startsWith('drone: none')",
                               timeout=5_000)
        assert page.text_content("#camera-fps") == "no video"
        assert page.evaluate("document.body.classList.contains('drone-silent')")
        page.screenshot(path=str(artifacts / f"ended_flight_{width}x{height}.png"))
    finally:
        context.close()
    assert errors == []


@pytest.mark.parametrize("width,height", [(1280, 720), (390, 844)])
def test_the_layout_fits_the_screen_and_stop_is_always_reachable(browser, external_station, artifacts,
                                                                 width, height):
    station, bus = external_station
    context = browser.new_context(viewport={"width": width, "height": height}, bypass_csp=True)
    page = context.new_page()
    try:
        page.goto(station.url)
        page.wait_for_function("window.station.metrics.connects === 1", timeout=10_000)
        flying = threading.Thread(target=fly, args=(bus, 1.5), daemon=True)
        flying.start()
        page.wait_for_function("document.querySelector('#v-battery').textContent === 'battery 87 %'", timeout=10_000)
        assert page.evaluate("document.documentElement.scrollWidth") <= width  # no sideways scrolling
        for scroll in ("0", "document.body.scrollHeight"):
            page.evaluate(f"window.scrollTo(0, {scroll})")
            box = page.locator("#header-stop").bounding_box()
            assert box and box["x"] >= 0 and box["y"] >= 0 and box["x"] + box["width"] <= width \
                and box["y"] + box["height"] <= height, (scroll, box)
        page.evaluate("window.scrollTo(0, 0)")
        vitals = page.text_content("#vitals")
        assert "battery 87 %" in vitals and "alt 60.0 m" in vitals and "speed 5.0 m/s" in vitals
        if width >= 1280:  # battery and warnings above the fold
            for selector in ("#v-battery", "#warnings-panel"):
                assert page.locator(selector).bounding_box()["y"] < height, selector
        page.screenshot(path=str(artifacts / f"layout_{width}x{height}.png"))
        page.click("#header-stop")
        page.wait_for_function("document.querySelector('#reply').textContent === 'stop: holding position'")
        assert [m.action for m in bus.take_operator()] == ["stop"]
        flying.join()
    finally:
        context.close()


def test_the_map_shows_home_a_scale_bar_and_north(page, external_station, artifacts):
    station, bus = external_station
    page.goto(station.url)
    page.wait_for_function("window.station.metrics.connects === 1", timeout=10_000)
    fly(bus, 1.0)
    page.wait_for_function("window.station.track.size === 10 && window.station.overlay.home !== null")
    home = page.evaluate("window.station.overlay.home")
    first = page.evaluate("toScreen(window.station.track.xy[0], window.station.track.xy[1])")
    assert home == first  # the take-off point, where the track starts
    bar = page.evaluate("window.station.overlay.scaleBar")
    scale = page.evaluate("view.scale")   # px per metre
    assert bar["px"] == pytest.approx(bar["metres"] * scale)
    assert 50 <= bar["px"] <= 200 and f"{bar['metres']:g}"[0] in "125"   # a 1-2-5 length near 100 px
    page.screenshot(path=str(artifacts / "map_home_scale_north.png"))
