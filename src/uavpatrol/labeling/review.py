"""``uavpatrol review DATASET``: a local page to look over a labelled folder and reject frames.

The page (``review_page.html``) shows every labelled frame's training crop with its
direction arrow and translation mark drawn over it, least sure first (sorted by the
labeler's ``tracker_score``, then by inliers), and lets the user reject or accept single
frames (click), ranges (shift-click, or "frames A to B") and everything shown. Decisions
are saved at once into ``DATASET/rejected.csv`` (column ``frame``), which ``uavpatrol
train`` honours (:func:`uavpatrol.data.dataset.rejected_frames`).

The server is Python's threaded HTTP server on the loopback interface:

* ``GET /`` the page; ``GET /api/frames`` the rows (JSON); ``GET /images/NAME`` a crop;
* ``POST /api/decide`` ``{"first": A, "last": B, "rejected": true|false}`` rejects or
  accepts the labelled frames ``A..B`` (inclusive) and answers the new rejected list.
"""

from __future__ import annotations

import math
import threading
from http import HTTPStatus
from http.server import ThreadingHTTPServer
from pathlib import Path

from uavpatrol.data.dataset import REJECTED_FILE, rejected_frames
from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_text
from uavpatrol.labeling.local_page import LocalPageHandler
from uavpatrol.labeling.writer import csv_text, read_table

PAGE = Path(__file__).with_name("review_page.html")
IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg"}


def _number(text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def review_rows(labels: list[dict], rejected: set[int]) -> list[dict]:
    """The rows of a labels.csv (dicts of strings) for the page, least sure first: by
    ``tracker_score``, then ``inliers``, then frame (missing numbers count as least sure)."""
    rows = []
    for row in labels:
        frame = int(row["frame"])
        rows.append({"frame": frame, "image": row["image"], "direction": _number(row.get("direction")),
                     "translation": _number(row.get("translation")),
                     "tracker_score": _number(row.get("tracker_score")), "inliers": _number(row.get("inliers")),
                     "rejected": frame in rejected})

    def sureness(row):
        score, inliers = row["tracker_score"], row["inliers"]
        return (score if math.isfinite(score) else -math.inf, inliers if math.isfinite(inliers) else -math.inf,
                row["frame"])

    rows.sort(key=sureness)
    return [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()} for r in rows]


def decide(rejected: set[int], labelled_frames, first: int, last: int, reject: bool) -> set[int]:
    """The rejected set after rejecting (or accepting) the labelled frames ``first..last``."""
    chosen = {f for f in labelled_frames if first <= f <= last}
    return (rejected | chosen) if reject else (rejected - chosen)


class ReviewServer:
    """The review page of one dataset folder on ``127.0.0.1:port`` (0: a free port)."""

    def __init__(self, dataset, port: int = 0):
        self.dataset = Path(dataset)
        labels = self.dataset / "labels.csv"
        if not labels.is_file():
            raise UserError(f"{self.dataset} has no labels.csv; give a folder written by `uavpatrol label`")
        self.labels = read_table(labels)
        self.frames = [int(r["frame"]) for r in self.labels]
        self.rejected = rejected_frames(self.dataset)
        self._lock = threading.Lock()
        self.httpd = ThreadingHTTPServer(("127.0.0.1", port), _handler(self))
        self.port = self.httpd.server_address[1]
        self._thread = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def rows(self) -> list[dict]:
        with self._lock:
            return review_rows(self.labels, self.rejected)

    def decide(self, first: int, last: int, reject: bool) -> list[int]:
        with self._lock:
            self.rejected = decide(self.rejected, self.frames, first, last, reject)
            atomic_write_text(self.dataset / REJECTED_FILE,
                              csv_text(("frame",), [{"frame": f} for f in sorted(self.rejected)]))
            return sorted(self.rejected)

    def start(self) -> "ReviewServer":
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="review-server", daemon=True)
        self._thread.start()
        return self

    def serve_forever(self) -> None:
        self.httpd.serve_forever()

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        if self._thread is not None:
            self._thread.join()


def _handler(server: ReviewServer):
    class Handler(LocalPageHandler):
        def do_GET(self):
            if not self.own_host():
                return
            if self.path == "/":
                self._send(HTTPStatus.OK, PAGE.read_bytes(), "text/html; charset=utf-8")
            elif self.path == "/api/frames":
                self._json({"dataset": str(server.dataset), "rows": server.rows()})
            elif self.path.startswith("/images/"):
                name = self.path[len("/images/"):]
                path = server.dataset / "images" / name
                if "/" in name or ".." in name or path.suffix not in IMAGE_TYPES or not path.is_file():
                    self._json({"error": f"no image {name}"}, HTTPStatus.NOT_FOUND)
                else:
                    self._send(HTTPStatus.OK, path.read_bytes(), IMAGE_TYPES[path.suffix])
            else:
                self._json({"error": f"no page {self.path}"}, HTTPStatus.NOT_FOUND)

        def do_POST(self):
            if not self.own_host():
                return
            if self.path != "/api/decide":
                self._json({"error": f"no endpoint {self.path}"}, HTTPStatus.NOT_FOUND)
                return
            try:
                body = self.read_json()
                first, last, reject = int(body["first"]), int(body["last"]), bool(body["rejected"])
            except (ValueError, KeyError, TypeError):
                self._json({"error": 'send {"first": A, "last": B, "rejected": true|false}'}, HTTPStatus.BAD_REQUEST)
                return
            self._json({"rejected": server.decide(min(first, last), max(first, last), reject)})

    return Handler
