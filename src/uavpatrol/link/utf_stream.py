"""Reading Java ``writeUTF`` frames (the authors' DJI app wire) from one TCP connection.

Both ends of the DJI-app protocol receive the same way: the link (telemetry from the
app) and the simulated app (missions from the station). :func:`receive_utf_frames` is
that loop; the framing itself stays pure in :mod:`uavpatrol.link.framing`.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Callable

from uavpatrol.link.framing import UtfFrameDecoder

POLL_S = 0.2
"""How often [s] a quiet connection checks whether it should close."""


def receive_utf_frames(conn: socket.socket, closing: threading.Event, on_body: Callable[[bytes], None]) -> str:
    """Call ``on_body(body)`` for every frame received on ``conn`` until ``closing`` is set
    or the connection ends; closes ``conn``. Returns why it ended: ``""`` (``closing``
    set), ``"closed by the peer"`` or ``"failed (...)"``."""
    conn.settimeout(POLL_S)
    decoder = UtfFrameDecoder()
    with conn:
        while not closing.is_set():
            try:
                data = conn.recv(65536)
            except socket.timeout:
                continue
            except OSError as exc:
                return f"failed ({exc})"
            if not data:
                return "closed by the peer"
            for body in decoder.feed(data):
                on_body(body)
    return ""
