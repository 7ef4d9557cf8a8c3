"""Who may watch and who may steer: the bind-address rule, the token, the origin check.

Rules (the station is reachable from the field network as soon as it binds to anything
but loopback, so the token is what stands between a passer-by and the drone):

- Binding to a loopback address (127.0.0.0/8, ::1, ``localhost``) needs no token.
- Binding to any other address needs a token of at least :data:`MIN_TOKEN_CHARS`
  characters; :func:`check_bind` refuses to start otherwise.
- When a token is configured, every control action (HTTP or WebSocket) must present it;
  without it HTTP answers 401, with a wrong one 403, and a WebSocket is closed with
  :data:`WS_CLOSE_UNAUTHORISED` / :data:`WS_CLOSE_FORBIDDEN`. Watching stays open.
- Browsers let any web page open a WebSocket to 127.0.0.1, so requests whose ``Origin``
  is not the station's own host are refused whatever the token (no cross-site steering).
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from dataclasses import dataclass
from urllib.parse import urlsplit

from uavpatrol.errors import UserError

MIN_TOKEN_CHARS = 12
MAX_TOKEN_CHARS = 256
WS_CLOSE_UNAUTHORISED = 4401
"""WebSocket close code: a control action came without a token."""
WS_CLOSE_FORBIDDEN = 4403
"""WebSocket close code: a wrong token, or a foreign origin."""


def is_loopback_host(host: str) -> bool:
    """True for ``localhost`` and every loopback IP address (v4 or v6)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    """A fresh random token (32 URL-safe characters) for a user who asks for one."""
    return secrets.token_urlsafe(24)


TOKEN_OPTIONS = "--token (uavpatrol station) or --station-token (uavpatrol fly)"


def check_bind(host: str, token: str | None) -> None:
    """Refuse an unsafe bind.

    Raises :class:`UserError` if ``host`` is not loopback and no token is given, or if a
    token is shorter than :data:`MIN_TOKEN_CHARS` / longer than :data:`MAX_TOKEN_CHARS`
    characters or holds characters other than printable ASCII.
    """
    if token is not None:
        if not MIN_TOKEN_CHARS <= len(token) <= MAX_TOKEN_CHARS:
            raise UserError(
                f"the station token must have {MIN_TOKEN_CHARS}..{MAX_TOKEN_CHARS} characters, "
                f"got {len(token)}; pass a longer token (for example {new_token()}) with {TOKEN_OPTIONS}")
        if not all(33 <= ord(c) <= 126 for c in token):
            raise UserError("the station token may hold only printable ASCII characters without spaces; "
                            f"pass another token with {TOKEN_OPTIONS}")
    if token is None and not is_loopback_host(host):
        raise UserError(
            f"refusing to bind the ground station to {host} without a token: anyone on that "
            f"network could steer the drone. Pass a token (for example {new_token()}) with "
            f"{TOKEN_OPTIONS}, or bind to 127.0.0.1")


@dataclass(frozen=True)
class AccessPolicy:
    """The station's access rules for one bind address and an optional token."""

    host: str
    port: int
    token: str | None = None

    def __post_init__(self):
        check_bind(self.host, self.token)
        if not 0 <= self.port <= 65535:
            raise UserError(f"port {self.port} is outside 0..65535; pass another --port")

    @property
    def token_required(self) -> bool:
        return self.token is not None

    def control_verdict(self, presented: str | None) -> int:
        """0 if a control action with ``presented`` may go ahead, else the HTTP status (401 / 403)."""
        if self.token is None:
            return 0
        if not presented:
            return 401
        if hmac.compare_digest(presented.encode("utf-8", "replace"), self.token.encode()):
            return 0
        return 403

    def origin_allowed(self, origin: str | None, host_header: str | None) -> bool:
        """True if a request's ``Origin`` is the station's own page.

        Non-browser clients send no ``Origin`` and are judged by the token alone. A browser
        request is allowed when its origin's host:port equals the ``Host`` it addressed (the
        page was served by this station).
        """
        if origin is None:
            return True
        if origin == "null" or not host_header:
            return False
        parts = urlsplit(origin)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            return False
        return parts.netloc.lower() == host_header.strip().lower()


def bearer_token(authorization: str | None) -> str | None:
    """The token of an ``Authorization: Bearer TOKEN`` header, else None."""
    if not authorization:
        return None
    scheme, _, value = authorization.partition(" ")
    if scheme.lower() != "bearer" or not value.strip():
        return None
    return value.strip()
