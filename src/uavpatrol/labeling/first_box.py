"""The first box without typing pixels: a local page where the user draws the navigator's box.

``uavpatrol label VIDEO`` without ``--box`` serves ``first_box_page.html`` on the loopback
interface. It shows the start frame at full resolution with *proposals*: the places of
highest local contrast at the size of a walker (a person with a calibration board on
their back stands out from the ground; :func:`propose_boxes`). The user clicks a
proposal or drags a box, and sends it; labelling then starts with that box, and the
command prints it as ``--box X,Y,W,H`` for scripts.

* ``GET /`` the page; ``GET /frame.png`` the frame; ``GET /api/proposals`` the frame size
  and the proposals (JSON);
* ``POST /api/box`` ``{"x": .., "y": .., "w": .., "h": ..}`` [px]: the box, checked like
  ``--box`` (answers 400 with the reason when it is not usable).
"""

from __future__ import annotations

import threading
from http import HTTPStatus
from http.server import ThreadingHTTPServer
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.labeling.local_page import LocalPageHandler

PAGE = Path(__file__).with_name("first_box_page.html")
WALKER_SIZE_FRAC = 0.012
"""A walker's box size as a share of the frame width (23 px at 1920 px: 60 m, 70 deg)."""


def propose_boxes(gray: np.ndarray, size_px: float, count: int = 5) -> list[tuple[float, float, float, float]]:
    """Up to ``count`` boxes ``(x, y, w, h)`` [px] of side ``size_px`` around the highest
    local standard deviations of ``gray`` over windows of that size, at least two sizes apart,
    best first."""
    size = max(3, int(round(size_px)))
    image = gray.astype(np.float32)
    mean = cv2.boxFilter(image, -1, (size, size))
    square = cv2.boxFilter(image * image, -1, (size, size))
    spread = np.sqrt(np.maximum(square - mean * mean, 0.0))
    half = size // 2 + 1
    spread[:half], spread[-half:], spread[:, :half], spread[:, -half:] = 0, 0, 0, 0
    boxes = []
    for _ in range(count):
        _, value, _, (u, v) = cv2.minMaxLoc(spread)
        if value <= 0:
            break
        boxes.append((u - size / 2.0, v - size / 2.0, float(size), float(size)))
        cv2.rectangle(spread, (u - 2 * size, v - 2 * size), (u + 2 * size, v + 2 * size), 0.0, -1)
    return boxes


class FirstBoxServer:
    """The page for one frame; :meth:`wait` returns the box the user sent.

    ``check(box)`` raises UserError for a box the labeler would refuse (its message is
    shown on the page)."""

    def __init__(self, bgr: np.ndarray, frame_index: int, check, port: int = 0):
        ok, png = cv2.imencode(".png", bgr)
        if not ok:
            raise RuntimeError("PNG encoder failed for the first frame")
        self.png, self.frame_index, self.check = png.tobytes(), frame_index, check
        self.height_px, self.width_px = bgr.shape[:2]
        gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        self.proposals = propose_boxes(gray, WALKER_SIZE_FRAC * self.width_px)
        self.box = None
        self._chosen = threading.Event()
        self.httpd = ThreadingHTTPServer(("127.0.0.1", port), _handler(self))
        self.port = self.httpd.server_address[1]
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="first-box-server", daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def choose(self, box) -> None:
        self.check(box)
        self.box = tuple(float(v) for v in box)
        self._chosen.set()

    def start(self) -> "FirstBoxServer":
        self._thread.start()
        return self

    def wait(self, timeout_s: float | None = None):
        """The box ``(x, y, w, h)`` [px] once sent, or None after ``timeout_s``."""
        self._chosen.wait(timeout_s)
        return self.box

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join()


def _handler(server: FirstBoxServer):
    class Handler(LocalPageHandler):
        def do_GET(self):
            if not self.own_host():
                return
            if self.path == "/":
                self._send(HTTPStatus.OK, PAGE.read_bytes(), "text/html; charset=utf-8")
            elif self.path == "/frame.png":
                self._send(HTTPStatus.OK, server.png, "image/png")
            elif self.path == "/api/proposals":
                self._json({"frame": server.frame_index, "width_px": server.width_px,
                            "height_px": server.height_px, "proposals": server.proposals})
            else:
                self._json({"error": f"no page {self.path}"}, HTTPStatus.NOT_FOUND)

        def do_POST(self):
            if not self.own_host():
                return
            if self.path != "/api/box":
                self._json({"error": f"no endpoint {self.path}"}, HTTPStatus.NOT_FOUND)
                return
            try:
                body = self.read_json()
                box = tuple(float(body[k]) for k in ("x", "y", "w", "h"))
                server.choose(box)
            except (ValueError, KeyError, TypeError):
                self._json({"error": 'send {"x": .., "y": .., "w": .., "h": ..} in pixels'}, HTTPStatus.BAD_REQUEST)
                return
            except UserError as exc:
                self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)
                return
            self._json({"box": server.box})

    return Handler
