"""In-process publish / subscribe between the runtime loop and its readers (the station).

The loop publishes (:meth:`MessageBus.publish`) every message of :mod:`uavpatrol.messages`;
a reader either registers a callback (called in the publisher's thread: it must be quick,
e.g. ``asyncio_loop.call_soon_threadsafe``) or takes a bounded :class:`Subscription` queue
that drops its oldest message when the reader falls behind, so a slow reader never slows
the 10 Hz loop. A callback registered late (a station attaching to a flight that has
begun) first receives each instruction's latest progress, so it knows which instruction
is active or done though it missed the moment.

The other way, the station calls :meth:`MessageBus.submit_operator` with an
:class:`~uavpatrol.messages.Operator` message. A ``stop`` also runs the stop
handlers at once in the caller's thread (the loop registers one that holds the drone
through the link), so the operator stop works even while the loop is stuck.
"""

from __future__ import annotations

import collections
import threading
from typing import Callable

from uavpatrol.messages import InstructionProgress, Message, Operator


class Subscription:
    """A bounded queue of published messages; ``maxlen`` messages at most (oldest dropped)."""

    def __init__(self, bus: "MessageBus", maxlen: int):
        if maxlen < 1:
            raise ValueError(f"a subscription needs room for at least one message, got {maxlen}")
        self._bus = bus
        self._queue: collections.deque = collections.deque(maxlen=maxlen)
        self._ready = threading.Condition()
        self.dropped = 0
        """Messages lost because the reader fell behind."""

    def _put(self, message: Message) -> None:
        with self._ready:
            if len(self._queue) == self._queue.maxlen:
                self.dropped += 1
            self._queue.append(message)
            self._ready.notify()

    def get(self, timeout_s: float | None = None) -> Message | None:
        """The next message, waiting at most ``timeout_s`` [s]; None on timeout."""
        with self._ready:
            if not self._queue and not self._ready.wait_for(lambda: bool(self._queue), timeout_s):
                return None
            return self._queue.popleft()

    def drain(self) -> list[Message]:
        """All queued messages, oldest first, without waiting."""
        with self._ready:
            items = list(self._queue)
            self._queue.clear()
            return items

    def close(self) -> None:
        self._bus._remove(self)


class MessageBus:
    """Thread-safe fan-out of runtime messages, and the operator's inbox."""

    def __init__(self):
        self._lock = threading.Lock()
        self._callbacks: list[Callable[[Message], None]] = []
        self._subscriptions: list[Subscription] = []
        self._operator: collections.deque[Operator] = collections.deque(maxlen=100)
        self._stop_handlers: list[Callable[[], None]] = []
        self._progress: dict[int, InstructionProgress] = {}
        """The latest progress of each instruction, by id (in the order they first appeared)."""

    def subscribe(self, maxlen: int = 1000) -> Subscription:
        """A new queue receiving every message published from now on."""
        sub = Subscription(self, maxlen)
        with self._lock:
            self._subscriptions.append(sub)
        return sub

    def add_callback(self, callback: Callable[[Message], None]) -> Callable[[], None]:
        """Call ``callback(message)`` for each message; returns a function that unregisters it.

        The callback first receives, at once and in this thread, the latest
        :class:`~uavpatrol.messages.InstructionProgress` of every instruction published so far
        (under the bus's lock, so nothing published meanwhile comes between: it must not call
        the bus). An exception raised by a callback is swallowed (a reader must not break the loop).
        """
        with self._lock:
            self._callbacks.append(callback)
            for progress in self._progress.values():
                try:
                    callback(progress)
                except Exception:  # noqa: BLE001 - as in publish
                    continue

        def remove() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)

        return remove

    def _remove(self, sub: Subscription) -> None:
        with self._lock:
            if sub in self._subscriptions:
                self._subscriptions.remove(sub)

    def publish(self, message: Message) -> None:
        with self._lock:
            if isinstance(message, InstructionProgress):
                self._progress[message.instruction_id] = message
            subs, callbacks = list(self._subscriptions), list(self._callbacks)
        for sub in subs:
            sub._put(message)
        for callback in callbacks:
            try:
                callback(message)
            except Exception:  # noqa: BLE001 - a faulty reader must never stop the flight loop
                continue

    def add_stop_handler(self, handler: Callable[[], None]) -> None:
        """Run ``handler()`` in the submitter's thread whenever an operator ``stop`` arrives."""
        with self._lock:
            self._stop_handlers.append(handler)

    def submit_operator(self, message: Operator) -> None:
        """Queue an operator message for the loop; a ``stop`` also runs the stop handlers now."""
        if not isinstance(message, Operator):
            raise TypeError(f"expected an Operator message, got {type(message).__name__}")
        with self._lock:
            self._operator.append(message)
            handlers = list(self._stop_handlers) if message.action == "stop" else []
        for handler in handlers:
            handler()

    def take_operator(self) -> list[Operator]:
        """Operator messages received since the last call, oldest first."""
        with self._lock:
            items = list(self._operator)
            self._operator.clear()
        return items
