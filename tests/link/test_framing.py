import json
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavpatrol.link.framing import (
    SIM_MAX_PACKET_BYTES, FramingError, PacketDecoder, UtfFrameDecoder, decode_utf_body, encode_json_utf,
    encode_packet, encode_utf, parse_json_object, parse_packet_header,
)


def test_write_utf_layout_matches_java():
    # Java: new DataOutputStream(out).writeUTF("{\"mission\":0}") -> 00 0d + the 13 bytes
    assert encode_utf('{"mission":0}') == b"\x00\x0d" + b'{"mission":0}'
    assert encode_utf("é") == b"\x00\x02\xc3\xa9"
    with pytest.raises(FramingError, match="65535"):
        encode_utf("x" * 65536)
    assert len(encode_utf("x" * 65535)) == 65537


def test_utf_decoder_reassembles_any_chunking_and_java_modified_utf8():
    stream = encode_utf("first") + encode_utf("zweite ü") + b"\x00\x02\xc0\x80"
    for size in (1, 2, 3, 7, len(stream)):
        decoder = UtfFrameDecoder()
        bodies = []
        for i in range(0, len(stream), size):
            bodies += decoder.feed(stream[i:i + size])
        assert [decode_utf_body(b) for b in bodies] == ["first", "zweite ü", "\x00"]
    # a surrogate pair as Java writes U+1F600
    assert decode_utf_body(b"\xed\xa0\xbd\xed\xb8\x80") == "\U0001F600"
    with pytest.raises(FramingError, match="UTF-8"):
        decode_utf_body(b"\xff\xfe")


def test_packet_round_trip_and_limits():
    packet = encode_packet({"type": "frame", "index": 3}, b"\xff\xd8jpeg")
    decoder = PacketDecoder()
    (head, payload), = decoder.feed(packet)
    assert parse_packet_header(head) == {"type": "frame", "index": 3} and payload == b"\xff\xd8jpeg"
    with pytest.raises(FramingError, match="exceeds"):
        PacketDecoder().feed(struct.pack(">II", SIM_MAX_PACKET_BYTES + 1, 2))
    with pytest.raises(FramingError, match="does not fit"):
        PacketDecoder().feed(struct.pack(">II", 10, 50) + b"x" * 6)
    with pytest.raises(FramingError, match="non-finite"):
        encode_packet({"x": float("nan")})
    with pytest.raises(FramingError, match="not JSON"):
        parse_packet_header(b"{nope")
    with pytest.raises(FramingError, match="valid JSON number"):
        parse_json_object('{"a": NaN}')
    with pytest.raises(FramingError, match="object"):
        parse_json_object("[1, 2]")


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=200), max_size=6))
def test_fuzz_utf_stream_decoder_never_raises_anything_else(chunks):
    decoder = UtfFrameDecoder()
    for chunk in chunks:
        for body in decoder.feed(chunk):
            try:
                parse_json_object(decode_utf_body(body))
            except FramingError:
                pass


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=200), max_size=6))
def test_fuzz_packet_decoder_raises_only_framing_error(chunks):
    decoder = PacketDecoder(max_packet_bytes=4096)
    try:
        for chunk in chunks:
            for head, _ in decoder.feed(chunk):
                try:
                    parse_packet_header(head)
                except FramingError:
                    pass
    except FramingError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.text(max_size=8), st.integers() | st.text(max_size=20) | st.booleans(), max_size=5),
       st.binary(max_size=100))
def test_packets_round_trip(header, payload):
    (head, body), = PacketDecoder().feed(encode_packet(header, payload))
    assert parse_packet_header(head) == json.loads(json.dumps(header)) and body == payload
    assert encode_json_utf(header)[2:].decode() == json.dumps(header, separators=(",", ":"))
