"""The review page: rows least sure first, decisions on ranges, and the real page in
Debian's chromium rejecting a range that training then leaves out."""

import http.client
import shutil
import threading
from http.server import ThreadingHTTPServer

import pytest

from uavpatrol.data.dataset import load_recordings, rejected_frames
from uavpatrol.labeling.local_page import LocalPageHandler
from uavpatrol.labeling.pipeline import LabelConfig, label_video
from uavpatrol.labeling.review import ReviewServer, decide, review_rows
from uavpatrol.labeling.writer import read_table

from .synthetic import render

CHROMIUM = "/usr/bin/chromium"


def test_rows_are_least_sure_first_and_missing_scores_lead():
    labels = [{"frame": "3", "image": "images/000003.png", "direction": "0.1", "translation": "0",
               "tracker_score": "0.95", "inliers": "80"},
              {"frame": "4", "image": "images/000004.png", "direction": "", "translation": "0.2",
               "tracker_score": "0.80", "inliers": "90"},
              {"frame": "5", "image": "images/000005.png", "direction": "-0.5", "translation": "0.1",
               "tracker_score": "", "inliers": ""},
              {"frame": "6", "image": "images/000006.png", "direction": "0.3", "translation": "0.1",
               "tracker_score": "0.80", "inliers": "60"}]
    rows = review_rows(labels, {4})
    assert [r["frame"] for r in rows] == [5, 6, 4, 3]
    assert rows[2] == {"frame": 4, "image": "images/000004.png", "direction": None, "translation": 0.2,
                       "tracker_score": 0.8, "inliers": 90.0, "rejected": True}


def test_decisions_touch_only_labelled_frames_of_the_range():
    assert decide({2}, [1, 2, 3, 5, 8], 3, 7, True) == {2, 3, 5}
    assert decide({2, 3, 5}, [1, 2, 3, 5, 8], 0, 3, False) == {5}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("review")
    footage = render(frames=40, walk_heading_deg=-20.0, seed=51)
    video = footage.write(folder / "walk.mp4")
    label_video(video, footage.box(0), folder / "ds", LabelConfig(min_motion_px_at_1920=60.0))
    return folder / "ds"


@pytest.fixture(scope="module")
def page():
    if shutil.which(CHROMIUM) is None:
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (.ci/run does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        pg = browser.new_page(viewport={"width": 1400, "height": 900})
        errors = []
        pg.on("pageerror", lambda exc: errors.append(str(exc)))
        yield pg
        browser.close()
        assert errors == [], f"the page raised: {errors}"


def test_the_page_rejects_a_range_and_training_leaves_it_out(dataset, page):
    frames = sorted(int(r["frame"]) for r in read_table(dataset / "labels.csv"))
    server = ReviewServer(dataset, port=0).start()
    try:
        page.goto(server.url)
        page.wait_for_selector(".card")
        assert page.locator(".card").count() == len(frames)
        scores = [float(t.split("score ")[1].split(" ")[0]) for t in page.locator(".caption").all_inner_texts()]
        assert scores == sorted(scores)
        # the arrow is drawn: the crop's pixels differ from the plain image under the arrow's start
        drawn = page.evaluate("""() => { const c = document.querySelector('.card canvas');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let yellow = 0; for (let i = 0; i < d.length; i += 4) if (d[i] > 240 && d[i+1] > 220 && d[i+2] < 80) yellow++;
            return yellow; }""")
        assert drawn > 20
        first, last = frames[2], frames[9]
        page.click(f".card[data-frame='{first}']")
        page.wait_for_selector(f".card.rejected[data-frame='{first}']")
        page.click(f".card[data-frame='{last}']", modifiers=["Shift"])
        page.wait_for_selector(f".card.rejected[data-frame='{last}']")
        assert rejected_frames(dataset) == set(frames[2:10])
        page.fill("#first", str(frames[4]))
        page.fill("#last", str(frames[5]))
        page.click("#accept-range")
        page.wait_for_function(f"() => !document.querySelector(\".card[data-frame='{frames[4]}']\")"
                               ".classList.contains('rejected')")
        assert page.locator(".card.rejected").count() == 6
    finally:
        server.stop()
    kept = load_recordings([dataset])[0].frames.tolist()
    assert kept == frames[:2] + frames[4:6] + frames[10:]


def test_the_local_pages_answer_only_at_their_own_address():
    """A request naming another host (DNS rebinding) is refused, as at the ground station."""
    class Page(LocalPageHandler):
        def do_GET(self):
            if self.own_host():
                self._json({"ok": True})

        def do_POST(self):
            if self.own_host():
                try:
                    self._json(self.read_json())
                except ValueError as exc:
                    self._json({"error": str(exc)}, 400)

    server = ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    port = server.server_address[1]
    try:

        def ask(method, host, body=None):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            conn.request(method, "/", body=body, headers={"Host": host})
            response = conn.getresponse()
            return response.status, response.read()
        assert ask("GET", f"127.0.0.1:{port}")[0] == 200
        assert ask("GET", f"evil.example:{port}")[0] == 421
        assert ask("POST", f"localhost:{port}", b'{"a": 1}') == (200, b'{"a": 1}')
        assert ask("POST", f"localhost:{port}", b"x" * 70_000)[0] == 400
    finally:
        server.shutdown()
        server.server_close()
