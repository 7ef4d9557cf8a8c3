"""The first box without typing pixels: proposals on a frame, and `uavpatrol label` without
--box serving the page that Debian's chromium draws the box on."""

import math
import shutil
import threading
import time

import cv2
import pytest

from uavpatrol.cli.main import main
from uavpatrol.labeling.first_box import propose_boxes
from uavpatrol.labeling.writer import read_table

from .synthetic import render

CHROMIUM = "/usr/bin/chromium"


def test_the_walker_is_the_first_proposal():
    footage = render(frames=1, seed=61, navigator_start=(200.0, 250.0))
    gray = cv2.cvtColor(footage.frames[0], cv2.COLOR_BGR2GRAY)
    boxes = propose_boxes(gray, 15, count=3)
    x, y, w, h = boxes[0]
    assert (w, h) == (15.0, 15.0) and len(boxes) == 3
    assert math.dist((x + w / 2, y + h / 2), footage.centres[0]) < 4.0


def test_label_without_a_box_serves_the_drawing_page(tmp_path, capsys):
    if shutil.which(CHROMIUM) is None:
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (.ci/run does)")
    from playwright.sync_api import sync_playwright

    footage = render(frames=40, walk_heading_deg=15.0, seed=62)
    video = footage.write(tmp_path / "walk.mp4")
    codes = []
    command = ["label", str(video), "--out", str(tmp_path / "ds"), "--port", "0", "--no-browser", "--quiet",
               "--min-motion", "60"]
    worker = threading.Thread(target=lambda: codes.append(main(command)), daemon=True)
    worker.start()
    printed = ""
    for _ in range(200):
        printed += capsys.readouterr().out
        if "http://" in printed:
            break
        time.sleep(0.05)
    url = "http://" + printed.split("http://")[1].split()[0]
    x, y, w, h = footage.box(0)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 900, "height": 600})
        errors = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(url)
        page.wait_for_function("() => document.getElementById('overlay').width === 640")
        origin = page.locator("#overlay").bounding_box()
        page.mouse.move(origin["x"] + x, origin["y"] + y)
        page.mouse.down()
        page.mouse.move(origin["x"] + x + w / 2, origin["y"] + y + h / 2)
        page.mouse.move(origin["x"] + x + w, origin["y"] + y + h)
        page.mouse.up()
        drawn = [float(v) for v in page.inner_text("#box").split(",")]
        page.click("#send")
        page.wait_for_function("() => document.getElementById('done').textContent || "
                               "document.getElementById('error').textContent")
        assert page.inner_text("#error") == ""
        browser.close()
    worker.join(timeout=120)
    assert errors == [] and codes == [0]
    assert max(abs(a - b) for a, b in zip(drawn, (x, y, w, h))) < 1.5
    assert f"box: --box {','.join(f'{v:g}' for v in drawn)}" in capsys.readouterr().out
    assert len(read_table(tmp_path / "ds" / "labels.csv")) > 15
