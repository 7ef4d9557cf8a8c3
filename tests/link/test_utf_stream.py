import socket
import threading

from uavpatrol.link.framing import encode_utf
from uavpatrol.link.utf_stream import receive_utf_frames


def test_frames_split_anyhow_arrive_whole_until_the_peer_closes():
    ours, theirs = socket.socketpair()
    stream = encode_utf('{"a": 1}') + encode_utf("é" * 40) + encode_utf("")
    for k in range(0, len(stream), 7):   # 7-byte chunks cut frames and lengths in two
        theirs.sendall(stream[k:k + 7])
    theirs.close()
    bodies = []
    assert receive_utf_frames(ours, threading.Event(), bodies.append) == "closed by the peer"
    assert bodies == [b'{"a": 1}', "é".encode() * 40, b""]
    assert ours.fileno() == -1   # closed


def test_a_quiet_connection_ends_when_told_to_close():
    ours, theirs = socket.socketpair()
    closing = threading.Event()
    result = []
    reader = threading.Thread(target=lambda: result.append(receive_utf_frames(ours, closing, print)))
    reader.start()
    closing.set()
    reader.join(2.0)
    theirs.close()
    assert result == [""] and not reader.is_alive()
