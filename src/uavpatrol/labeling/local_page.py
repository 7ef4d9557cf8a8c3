"""The request handler both local labelling pages share (the first box, the review).

Each page is served on 127.0.0.1 for the user's own browser. The handler answers only
requests whose ``Host`` is that address (a page elsewhere in the browser cannot reach it
through DNS rebinding, as with the ground station) and reads JSON bodies of at most
:data:`MAX_BODY_BYTES`; it never logs each request (the terminal shows the address).
"""

from __future__ import annotations

import json
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler

MAX_BODY_BYTES = 65_536
"""Largest JSON body a page accepts [bytes]: a box or a range of frames is a few dozen."""


class LocalPageHandler(BaseHTTPRequestHandler):
    """Sending, JSON in and out, and the Host check; a page's handler adds ``do_GET`` / ``do_POST``."""

    def log_message(self, *args):
        pass

    def own_host(self) -> bool:
        """Whether the request names this server's own address; answers 421 when it does not."""
        port = self.server.server_address[1]
        if self.headers.get("Host", "") in (f"127.0.0.1:{port}", f"localhost:{port}"):
            return True
        self._json({"error": "this page answers only at its own address"}, HTTPStatus.MISDIRECTED_REQUEST)
        return False

    def read_json(self):
        """The request's JSON body; ValueError for a missing, oversized or malformed one."""
        length = int(self.headers.get("Content-Length", 0))
        if not 0 < length <= MAX_BODY_BYTES:
            raise ValueError(f"a JSON body of 1 to {MAX_BODY_BYTES} bytes is expected")
        return json.loads(self.rfile.read(length))

    def _send(self, status, body: bytes, content_type: str):
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, value, status=HTTPStatus.OK):
        self._send(status, json.dumps(value).encode(), "application/json")
