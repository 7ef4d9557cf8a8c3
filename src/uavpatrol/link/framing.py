"""Byte framing of the two TCP wires. Pure: bytes in, messages out, no sockets.

Java ``writeUTF`` framing (the authors' DJI app): a 2-byte big-endian length, then
that many bytes of (modified) UTF-8; at most 65535 bytes. Java's "modified UTF-8"
writes U+0000 as ``C0 80`` and characters beyond the BMP as surrogate pairs; JSON
text from the app never needs either, and the decoder accepts both spellings.

Simulator packets (:mod:`uavpatrol.link.simproto`): a 4-byte big-endian total length
``n``, a 4-byte big-endian header length ``h``, ``h`` bytes of UTF-8 JSON header, then
``n - 4 - h`` bytes of binary payload (a JPEG image, or nothing).

Decoders are incremental (``feed`` any chunking of the stream) and return raw bodies;
:func:`decode_utf_body` / :func:`parse_packet_header` turn one body into text / a dict
or raise :class:`FramingError` for that message alone (the stream stays in sync). A
length beyond the limit raises from ``feed``: the stream is then out of sync and the
connection must be closed.
"""

from __future__ import annotations

import json
import struct

UTF_MAX_BYTES = 65535
SIM_MAX_PACKET_BYTES = 8 * 2**20
SIM_MAX_HEADER_BYTES = 64 * 2**10


class FramingError(ValueError):
    """Bytes that are not a valid frame of the wire; the text says why."""


def encode_utf(text: str) -> bytes:
    """One ``writeUTF`` frame; FramingError if the UTF-8 text exceeds 65535 bytes."""
    body = text.encode("utf-8")
    if len(body) > UTF_MAX_BYTES:
        raise FramingError(f"text of {len(body)} UTF-8 bytes does not fit writeUTF's {UTF_MAX_BYTES}")
    return struct.pack(">H", len(body)) + body


def decode_utf_body(body: bytes) -> str:
    """The text of one ``writeUTF`` body; FramingError when it is not (modified) UTF-8."""
    try:
        return body.replace(b"\xc0\x80", b"\x00").decode("utf-8", errors="surrogatepass").encode(
            "utf-16", errors="surrogatepass").decode("utf-16")
    except UnicodeError as exc:
        raise FramingError(f"frame is not (modified) UTF-8: {exc}") from exc


class UtfFrameDecoder:
    """Incremental splitter of a ``writeUTF`` stream into frame bodies."""

    def __init__(self):
        self._buffer = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        """Append received bytes; return the complete frames' bodies, oldest first."""
        self._buffer += data
        bodies = []
        while len(self._buffer) >= 2:
            (length,) = struct.unpack_from(">H", self._buffer)
            if len(self._buffer) < 2 + length:
                break
            bodies.append(bytes(self._buffer[2:2 + length]))
            del self._buffer[:2 + length]
        return bodies


def encode_json_utf(obj: dict) -> bytes:
    """A JSON object as one ``writeUTF`` frame (compact, no NaN)."""
    try:
        text = json.dumps(obj, separators=(",", ":"), allow_nan=False)
    except ValueError as exc:
        raise FramingError(f"cannot encode a non-finite number as JSON: {exc}") from exc
    return encode_utf(text)


def parse_json_object(text: str) -> dict:
    """A JSON object from text; FramingError for anything else (NaN / Infinity refused)."""
    def refuse(name):
        raise FramingError(f"{name} is not a valid JSON number")

    try:
        obj = json.loads(text, parse_constant=refuse)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise FramingError(f"not JSON: {exc}") from exc
    if not isinstance(obj, dict):
        raise FramingError(f"expected a JSON object, got {type(obj).__name__}")
    return obj


def encode_packet(header: dict, payload: bytes = b"") -> bytes:
    """One simulator packet; FramingError if header or whole packet exceeds the limits."""
    try:
        head = json.dumps(header, separators=(",", ":"), allow_nan=False).encode("utf-8")
    except ValueError as exc:
        raise FramingError(f"cannot encode a non-finite number as JSON: {exc}") from exc
    if len(head) > SIM_MAX_HEADER_BYTES:
        raise FramingError(f"packet header of {len(head)} bytes exceeds {SIM_MAX_HEADER_BYTES}")
    total = 4 + len(head) + len(payload)
    if total > SIM_MAX_PACKET_BYTES:
        raise FramingError(f"packet of {total} bytes exceeds {SIM_MAX_PACKET_BYTES}")
    return struct.pack(">II", total, len(head)) + head + payload


def parse_packet_header(head: bytes) -> dict:
    """The JSON object of one packet header; FramingError when it is not UTF-8 JSON."""
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FramingError(f"packet header is not UTF-8: {exc}") from exc
    return parse_json_object(text)


class PacketDecoder:
    """Incremental splitter of a simulator stream into ``(header bytes, payload bytes)``."""

    def __init__(self, max_packet_bytes: int = SIM_MAX_PACKET_BYTES):
        self._buffer = bytearray()
        self._max = max_packet_bytes

    def feed(self, data: bytes) -> list[tuple[bytes, bytes]]:
        self._buffer += data
        packets = []
        while len(self._buffer) >= 4:
            (total,) = struct.unpack_from(">I", self._buffer)
            if total > self._max:
                raise FramingError(f"packet length {total} exceeds {self._max} bytes")
            if total < 4:
                raise FramingError(f"packet length {total} shorter than its header-length field")
            if len(self._buffer) < 4 + total:
                break
            (head_len,) = struct.unpack_from(">I", self._buffer, 4)
            if head_len > min(total - 4, SIM_MAX_HEADER_BYTES):
                raise FramingError(f"header length {head_len} does not fit a packet of {total} bytes")
            head = bytes(self._buffer[8:8 + head_len])
            payload = bytes(self._buffer[8 + head_len:4 + total])
            del self._buffer[:4 + total]
            packets.append((head, payload))
        return packets
