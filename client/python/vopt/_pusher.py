"""vopt.AsyncPusher: pushes timesteps from a bounded queue on a thread of its
own, so a simulation's main loop never waits for the network (unless it
asks to, with policy "block") -- the Python twin of the C++ AsyncPusher."""
from __future__ import annotations

import collections
import threading
from dataclasses import dataclass
from typing import Any, Callable, Deque, Optional, Sequence, Tuple

from ._client import Client
from ._errors import Error, error, invalid
from ._types import PushResult
from ._volume import Volume, boolean, integer, name, prepare_volume, vec3


@dataclass
class Counters:
    """``queued``: accepted by ``push()``; ``pushed``: landed; ``dropped``:
    evicted unsent by a newer timestep (drop_oldest); ``failed``: sent and refused."""

    queued: int = 0
    pushed: int = 0
    dropped: int = 0
    failed: int = 0


@dataclass
class PushOutcome:
    """What ``on_done`` receives for every timestep sent: its step, and the
    ``PushResult`` or the ``vopt.Error``."""

    step: int
    result: Optional[PushResult] = None
    error: Optional[Error] = None


@dataclass
class _Item:
    step: int
    volume: Volume
    spacing: Tuple[float, float, float]
    origin: Tuple[float, float, float]
    replace: bool = False


class AsyncPusher:
    """Pushes timesteps of one scene in the background.

    ``capacity``: timesteps waiting at most (the one being sent not
    counted). ``policy``: ``"drop_oldest"`` (``push()`` never waits; when
    the queue is full the oldest waiting timestep is dropped and counted) or
    ``"block"`` (``push()`` waits for room). ``on_done(PushOutcome)`` is
    called on the pusher's thread after each send. ``push()`` copies the
    array, so the caller may overwrite it at once. Use it as a context
    manager, or call ``close()`` (which flushes) at the end."""

    def __init__(self, client: Client, scene: str, capacity: int = 2, policy: str = "drop_oldest",
                 on_done: Optional[Callable[[PushOutcome], None]] = None) -> None:
        if not isinstance(client, Client):
            raise invalid("client", "expected a vopt.Client, got %r" % (client,))
        if policy not in ("drop_oldest", "block"):
            raise invalid("policy", "expected 'drop_oldest' or 'block', got %r" % (policy,))
        self.client = client
        self.scene = name(scene, "scene")
        self.capacity = integer(capacity, "capacity", 1)
        self.policy = policy
        self._on_done = on_done
        self._queue: Deque[_Item] = collections.deque()
        self._cv = threading.Condition()
        self._busy = False
        self._closed = False
        self._counters = Counters()
        self._last_error: Optional[Error] = None
        self._thread = threading.Thread(target=self._loop, name="vopt-pusher-" + self.scene, daemon=True)
        self._thread.start()

    def push(self, array: Any, step: int, spacing: Sequence[float] = (1.0, 1.0, 1.0),
             origin: Sequence[float] = (0.0, 0.0, 0.0), *, layout: Optional[str] = None,
             timeout: Optional[float] = None, replace: bool = False) -> bool:
        """Copies ``array`` (as ``Client.push`` takes it, ``layout`` and
        ``replace`` too) and queues it as timestep ``step``. Returns True once queued; with policy "block"
        and a ``timeout`` (seconds), False if no room came in time. Bad
        inputs raise ``InvalidArgument`` here, at once; send failures are
        counted and kept in ``last_error``."""
        item = _Item(integer(step, "step"), prepare_volume(array, copy=True, layout=layout), vec3(spacing, "spacing", positive=True),
                     vec3(origin, "origin"), boolean(replace, "replace"))
        with self._cv:
            if self._closed:
                raise error("FAILED_PRECONDITION", "AsyncPusher for %r is closed" % self.scene)
            if len(self._queue) >= self.capacity:
                if self.policy == "drop_oldest":
                    while len(self._queue) >= self.capacity:
                        self._queue.popleft()
                        self._counters.dropped += 1
                elif not self._cv.wait_for(lambda: len(self._queue) < self.capacity or self._closed, timeout):
                    return False
                if self._closed:
                    raise error("FAILED_PRECONDITION", "AsyncPusher for %r is closed" % self.scene)
            self._queue.append(item)
            self._counters.queued += 1
            self._cv.notify_all()
        return True

    def flush(self, timeout: Optional[float] = None) -> bool:
        """Waits until every queued timestep was sent (or failed); False on timeout."""
        with self._cv:
            return self._cv.wait_for(lambda: not self._queue and not self._busy, timeout)

    def close(self, timeout: Optional[float] = None) -> None:
        """Flushes, then stops the thread. Later ``push()`` calls raise."""
        self.flush(timeout)
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        self._thread.join(timeout)

    @property
    def counters(self) -> Counters:
        """A snapshot of the counters."""
        with self._cv:
            c = self._counters
            return Counters(c.queued, c.pushed, c.dropped, c.failed)

    @property
    def last_error(self) -> Optional[Error]:
        """The last failed send's error (None if none failed)."""
        with self._cv:
            return self._last_error

    @property
    def pending(self) -> int:
        """Timesteps queued or being sent."""
        with self._cv:
            return len(self._queue) + (1 if self._busy else 0)

    def __enter__(self) -> "AsyncPusher":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _loop(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._queue or self._closed)
                if not self._queue:
                    return  # closed and drained
                item = self._queue.popleft()
                self._busy = True
                self._cv.notify_all()  # room for a blocked push()
            outcome = PushOutcome(step=item.step)
            try:
                outcome.result = self.client._push_volume(self.scene, item.step, item.volume, item.spacing,
                                                          item.origin, None, None, item.replace)
            except Error as e:
                outcome.error = e
            except Exception as e:  # noqa: BLE001 - never let the thread die silently
                outcome.error = error("UNKNOWN", "%s: %s" % (type(e).__name__, e))
            if self._on_done is not None:
                try:
                    self._on_done(outcome)
                except Exception:  # noqa: BLE001 - a callback's failure is the caller's
                    pass
            with self._cv:
                self._busy = False
                if outcome.error is None:
                    self._counters.pushed += 1
                else:
                    self._counters.failed += 1
                    self._last_error = outcome.error
                self._cv.notify_all()
