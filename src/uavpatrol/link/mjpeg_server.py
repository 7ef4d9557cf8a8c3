"""A minimal MJPEG-over-HTTP camera stream (``multipart/x-mixed-replace``), as IP cameras and
many drone video bridges serve it; OpenCV / FFmpeg open ``http://HOST:PORT/video.mjpg``.

:meth:`MjpegServer.publish` hands over the newest JPEG; each client thread sends every new
image once (a slow client skips images rather than delaying the others).
"""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

BOUNDARY = b"uavpatrolframe"
PATH = "/video.mjpg"


class MjpegServer:
    def __init__(self, host: str = "127.0.0.1", port: int = 8554):
        self._jpeg: bytes | None = None
        self._count = 0
        self._new = threading.Condition()
        self._closing = threading.Event()
        server = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 - http.server's naming
                if self.path.split("?")[0] != PATH:
                    self.send_error(404, f"the camera stream is at {PATH}")
                    return
                self.send_response(200)
                self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY.decode()}")
                self.send_header("Cache-Control", "no-cache")
                self.end_headers()
                seen = -1
                while not server._closing.is_set():
                    jpeg, seen = server._wait_newer(seen)
                    if jpeg is None:
                        continue
                    try:
                        self.wfile.write(b"--" + BOUNDARY + b"\r\nContent-Type: image/jpeg\r\nContent-Length: "
                                         + str(len(jpeg)).encode() + b"\r\n\r\n" + jpeg + b"\r\n")
                        self.wfile.flush()
                    except OSError:
                        return

            def log_message(self, *args):
                pass

        self._http = ThreadingHTTPServer((host, port), Handler)
        self._http.daemon_threads = True
        self._thread = threading.Thread(target=self._http.serve_forever, name="mjpeg", daemon=True)

    @property
    def port(self) -> int:
        return self._http.server_address[1]

    @property
    def url(self) -> str:
        return f"http://{self._http.server_address[0]}:{self.port}{PATH}"

    def start(self) -> "MjpegServer":
        self._thread.start()
        return self

    def publish(self, jpeg: bytes) -> None:
        with self._new:
            self._jpeg, self._count = jpeg, self._count + 1
            self._new.notify_all()

    def _wait_newer(self, seen: int) -> tuple[bytes | None, int]:
        with self._new:
            self._new.wait_for(lambda: self._count != seen or self._closing.is_set(), 0.5)
            return (self._jpeg, self._count) if self._count != seen else (None, seen)

    def close(self) -> None:
        self._closing.set()
        with self._new:
            self._new.notify_all()
        self._http.shutdown()
        self._http.server_close()
