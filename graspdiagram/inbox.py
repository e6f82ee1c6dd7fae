"""Inbox: where the world outside a simulation (a person, a microphone thread, a script) hands
requests to a diagram. A LeafSystem polls it in a periodic update and keeps what it took in its
own state, so the diagram stays the only owner of its state."""

from __future__ import annotations

import threading
from collections import deque
from typing import Generic, TypeVar

T = TypeVar("T")


class Inbox(Generic[T]):
    """A thread-safe first-in first-out queue of requests waiting to be taken."""

    def __init__(self):
        self._queue: deque[T] = deque()
        self._lock = threading.Lock()

    def say(self, request: T) -> None:
        with self._lock:
            self._queue.append(request)

    def take(self) -> T | None:
        with self._lock:
            return self._queue.popleft() if self._queue else None

    def __len__(self) -> int:
        with self._lock:
            return len(self._queue)
