"""Who may watch and who may steer: the bind-address rule, the token, the origin check.

Rules (the station is reachable from the field network as soon as it binds to anything
but loopback, so the token is what stands between a passer-by and the drone):

- Binding to a loopback address (127.0.0.0/8, ::1, ``localhost``) needs no token.
- Binding to any other address needs a token of at least :data:`MIN_TOKEN_CHARS`
  characters; :func:`check_bind` refuses to start otherwise.
- When a token is configured, every control action (HTTP or WebSocket) must present it;
  without it HTTP answers 401, with a wrong one 403, and a WebSocket is closed with
  :data:`WS_CLOSE_UNAUTHORISED` / :data:`WS_CLOSE_FORBIDDEN`. Watching stays open.
- Every request must name the station's own address in its ``Host``: the IP address and
  port the connection arrived at (or ``localhost`` on loopback). Any other name is answered
  421 (a WebSocket is refused before its handshake), so a DNS-rebinding page at
  ``evil.example`` that resolves to 127.0.0.1 reaches nothing (:func:`host_allowed`).
- Browsers let any web page open a WebSocket to 127.0.0.1, so requests whose ``Origin``
  is not the station's own address are refused whatever the token (no cross-site steering).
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


def split_host(host_header: str) -> tuple[str, int | None] | None:
    """``(host, port)`` of a ``Host`` header (port None when absent; IPv6 without brackets),
    or None when it is not HOST[:PORT]."""
    text = host_header.strip().lower()
    if text.startswith("["):
        host, sep, rest = text[1:].partition("]")
        if not sep or (rest and not rest.startswith(":")):
            return None
        port_text = rest[1:] if rest else ""
    else:
        host, _, port_text = text.partition(":") if text.count(":") == 1 else (text, "", "")
    if not host or (port_text and not port_text.isdigit()):
        return None
    return host, int(port_text) if port_text else None


def host_allowed(host_header: str | None, local_address: tuple[str, int] | None) -> bool:
    """True when a request's ``Host`` names the address the connection arrived at
    (``local_address`` = (IP, port) of this end of the socket): that IP, or ``localhost``
    when it is a loopback one, and that port (80 when the header names none)."""
    if not host_header or local_address is None:
        return False
    parsed = split_host(host_header)
    if parsed is None:
        return False
    host, port = parsed
    local_ip, local_port = local_address[0].lower(), int(local_address[1])
    if (80 if port is None else port) != local_port:
        return False
    if host == "localhost":
        return is_loopback_host(local_ip)
    try:
        return ipaddress.ip_address(host) == ipaddress.ip_address(local_ip)
    except ValueError:
        return False  # a name: only an attacker's DNS makes one point here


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
