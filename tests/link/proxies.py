"""Faulty networks on loopback: a UDP proxy that drops packets, a TCP proxy that delays them."""
import collections
import random
import socket
import threading
import time


class LossyUdpProxy:
    """Forwards datagrams between a sender (which sends to ``port``) and ``target_port``,
    dropping each one (both ways) with probability ``drop``."""

    def __init__(self, target_port: int, drop: float, seed: int = 0):
        self.drop, self.rng = drop, random.Random(seed)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.port, self.target = self.front.getsockname()[1], ("127.0.0.1", target_port)
        self.sender = None
        self.passed = self.dropped = 0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        for fn in (self._forward, self._backward):
            threading.Thread(target=fn, daemon=True).start()

    def _keep(self) -> bool:
        with self._lock:
            keep = self.rng.random() >= self.drop
            self.passed += keep
            self.dropped += not keep
            return keep

    def _forward(self):
        self.front.settimeout(0.1)
        while not self._stop.is_set():
            try:
                data, self.sender = self.front.recvfrom(65536)
            except (socket.timeout, OSError):
                continue
            if self._keep():
                self.back.sendto(data, self.target)

    def _backward(self):
        self.back.settimeout(0.1)
        while not self._stop.is_set():
            try:
                data, _ = self.back.recvfrom(65536)
            except (socket.timeout, OSError):
                continue
            if self.sender is not None and self._keep():
                self.front.sendto(data, self.sender)

    def close(self):
        self._stop.set()
        time.sleep(0.15)
        self.front.close()
        self.back.close()


class DelayTcpProxy:
    """Accepts on ``port`` and relays to ``target_port``; bytes towards the client are held
    back ``delay_s`` seconds (change it at any time)."""

    def __init__(self, target_port: int):
        self.delay_s = 0.0
        self.target = ("127.0.0.1", target_port)
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self._stop = threading.Event()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        self.server.settimeout(0.1)
        while not self._stop.is_set():
            try:
                client, _ = self.server.accept()
            except (socket.timeout, OSError):
                continue
            upstream = socket.create_connection(self.target)
            threading.Thread(target=self._pump, args=(client, upstream, False), daemon=True).start()
            threading.Thread(target=self._pump, args=(upstream, client, True), daemon=True).start()

    def _pump(self, source, sink, delayed):
        queue = collections.deque()
        ready = threading.Condition()

        def release():
            while not self._stop.is_set():
                with ready:
                    ready.wait_for(lambda: queue or self._stop.is_set(), 0.1)
                    if not queue:
                        continue
                    due, data = queue[0]
                if time.monotonic() < due:
                    time.sleep(min(0.005, due - time.monotonic()))
                    continue
                with ready:
                    queue.popleft()
                try:
                    sink.sendall(data)
                except OSError:
                    return

        threading.Thread(target=release, daemon=True).start()
        source.settimeout(0.1)
        while not self._stop.is_set():
            try:
                data = source.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                break
            with ready:
                queue.append((time.monotonic() + (self.delay_s if delayed else 0.0), data))
                ready.notify()

    def close(self):
        self._stop.set()
        self.server.close()
