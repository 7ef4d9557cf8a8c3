"""The station against hostile clients, over a real server on loopback: a foreign Host (DNS
rebinding), a path in patrol_start, a 10 MB body, deeply nested JSON, and a slow patrol
start that must not stall the event loop."""
import http.client
import json
import socket
import threading
import time

import pytest

from uavpatrol.runtime.bus import MessageBus
from uavpatrol.station import simulated
from uavpatrol.station.auth import host_allowed
from uavpatrol.station.launch import StationConfig, build_station, start_station_thread
from uavpatrol.station.protocol import ProtocolError, parse_client_message


@pytest.mark.parametrize("host,local,allowed", [
    ("127.0.0.1:8765", ("127.0.0.1", 8765), True),
    ("localhost:8765", ("127.0.0.1", 8765), True),
    ("LOCALHOST:8765", ("127.0.0.1", 8765), True),
    ("[::1]:8765", ("::1", 8765), True),
    ("192.168.1.20:8765", ("192.168.1.20", 8765), True),
    ("evil.example:8765", ("127.0.0.1", 8765), False),   # DNS rebinding: a name pointing here
    ("127.0.0.1:9999", ("127.0.0.1", 8765), False),
    ("127.0.0.2:8765", ("127.0.0.1", 8765), False),
    ("localhost:8765", ("192.168.1.20", 8765), False),
    ("127.0.0.1", ("127.0.0.1", 80), True),
    ("127.0.0.1", ("127.0.0.1", 8765), False),
    ("", ("127.0.0.1", 8765), False),
    ("127.0.0.1:80:80", ("127.0.0.1", 80), False),
    ("[::1", ("::1", 8765), False),
])
def test_host_allowed(host, local, allowed):
    assert host_allowed(host, local) is allowed


def test_deeply_nested_json_is_refused_cleanly():
    with pytest.raises(ProtocolError, match="nested too deeply"):
        parse_client_message("[" * 5000)
    with pytest.raises(ProtocolError, match="nested too deeply"):
        parse_client_message('{"type": "ping", "t_ms": ' + "[" * 4000 + "]" * 4000 + "}")


class SlowStarter:
    """A patrol starter that takes ``delay_s`` and records what it was asked for."""

    def __init__(self, delay_s=0.0):
        self.delay_s, self.calls = delay_s, []

    def __call__(self, world, model, altitude_m, instructions):
        self.calls.append(world)
        time.sleep(self.delay_s)
        raise ValueError("no simulator in this test")


@pytest.fixture
def station():
    starter = SlowStarter(delay_s=2.0)
    hub = build_station(StationConfig(port=0, worlds=(3,), models=("oracle",)), bus=MessageBus(),
                        patrol_starter=starter)
    server = start_station_thread(hub, port=0)
    server.starter = starter
    yield server
    server.stop()


def request(station, method, path, body=None, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", station.port, timeout=10)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def test_a_foreign_host_is_misdirected_and_its_websocket_refused(station):
    evil = f"evil.example:{station.port}"
    assert request(station, "GET", "/", headers={"Host": evil})[0] == 421
    body = json.dumps({"type": "button", "name": "stop"})
    status, _ = request(station, "POST", "/api/control", body, {"Host": evil, "Origin": f"http://{evil}",
                                                                 "Content-Type": "application/json"})
    assert status == 421  # the origin matched the host the attacker chose: refused all the same
    assert request(station, "GET", "/api/state", headers={"Host": f"localhost:{station.port}"})[0] == 200
    assert request(station, "GET", "/api/state")[0] == 200  # 127.0.0.1:PORT

    def handshake(host):
        with socket.create_connection(("127.0.0.1", station.port), timeout=5) as sock:
            sock.sendall(f"GET /ws HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                         f"Origin: http://{host}\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                         "Sec-WebSocket-Version: 13\r\n\r\n".encode())
            return sock.recv(4096).decode("latin-1").split("\r\n")[0]

    assert handshake(evil) == "HTTP/1.1 403 Forbidden"
    assert handshake(f"127.0.0.1:{station.port}") == "HTTP/1.1 101 Switching Protocols"


def test_patrol_start_takes_only_the_stations_worlds(station):
    replies = []
    for world in ("/etc/passwd", "/no/such/file.json", 7, 3):
        body = json.dumps({"type": "patrol_start", "world": world, "model": "oracle", "altitude_m": 60})
        status, reply = request(station, "POST", "/api/control", body, {"Content-Type": "application/json"})
        replies.append((status, json.loads(reply)["message"]))
    assert [s for s, _ in replies] == [409] * 4
    assert replies[0][1] == "world '/etc/passwd' is not offered by this station; choose one of 3"
    assert replies[1][1] == "world '/no/such/file.json' is not offered by this station; choose one of 3"
    assert "not offered" in replies[2][1] and "no simulator in this test" in replies[3][1]
    assert station.starter.calls == [3]  # nothing else was ever opened


def test_a_10_mb_body_is_refused_before_it_is_read(station):
    with socket.create_connection(("127.0.0.1", station.port), timeout=5) as sock:
        sock.sendall(f"POST /api/control HTTP/1.1\r\nHost: 127.0.0.1:{station.port}\r\n"
                     f"Content-Type: application/json\r\nContent-Length: {10 * 1024 * 1024}\r\n\r\n".encode()
                     + b"{" * 1000)
        answer = sock.recv(4096).decode("latin-1")  # only 1000 of the 10 MB were sent
    assert answer.startswith("HTTP/1.1 413")
    conn = http.client.HTTPConnection("127.0.0.1", station.port, timeout=10)
    conn.putrequest("POST", "/api/control")
    conn.putheader("Transfer-Encoding", "chunked")
    conn.endheaders()
    for _ in range(3):  # no Content-Length: read only up to the limit
        conn.send(b"1000\r\n" + b"x" * 4096 + b"\r\n")
    assert conn.getresponse().status == 413
    conn.close()


def test_nested_json_over_http_is_a_400(station):
    status, reply = request(station, "POST", "/api/control", "[" * 5000, {"Content-Type": "application/json"})
    assert status == 400 and "nested too deeply" in json.loads(reply)["message"]


def test_a_slow_patrol_start_does_not_stall_the_station(station):
    body = json.dumps({"type": "patrol_start", "world": 3, "model": "oracle", "altitude_m": 60})
    started = threading.Thread(target=request, args=(station, "POST", "/api/control", body,
                                                     {"Content-Type": "application/json"}))
    started.start()
    time.sleep(0.3)  # the starter now sleeps 2 s
    t0 = time.monotonic()
    assert request(station, "GET", "/api/state")[0] == 200
    assert time.monotonic() - t0 < 1.0
    started.join(10.0)


def test_the_world_cache_is_bounded_and_holds_only_offered_worlds(monkeypatch):
    loads = []
    monkeypatch.setattr("uavpatrol.sim.world.load_world", lambda spec: loads.append(spec) or f"world {spec}")
    monkeypatch.setattr(simulated, "map_from_world", lambda world, revision, max_size_px: f"map of {world}")
    patrols = simulated.SimulatedPatrols(worlds=tuple(range(10)))
    for spec in (0, 1, 2, 3, 4, 0, 4):
        assert patrols.map_of(spec) == f"map of world {spec}"
    assert loads == [0, 1, 2, 3, 4, 0]  # 0 was evicted by 4 (4 kept at once), 4 was still there
    assert len(patrols._loaded) == simulated.MAX_CACHED_WORLDS
    with pytest.raises(ValueError, match="not offered"):
        patrols.world("/etc/passwd")
    assert loads == [0, 1, 2, 3, 4, 0]
