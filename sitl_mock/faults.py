"""Seeded link faults applied to whole datagrams, one :class:`FaultyPipe` per vehicle and direction.

A datagram offered to a pipe is, in this order: dropped if the pipe is ``silent``; dropped with
probability ``loss``; otherwise scheduled for delivery after ``latency_ms`` plus a uniform
jitter in ``[-jitter_ms, +jitter_ms]`` (never before now).  With probability ``reorder`` it is
held back a further ``reorder_hold_ms`` so that later datagrams overtake it, and with
probability ``duplicate`` a second copy is scheduled with its own independent delay.  All
randomness comes from one ``random.Random`` per pipe, seeded from the fleet seed, the sysid and
the direction, so a run with the same seed and the same traffic repeats the same faults.
"""
from __future__ import annotations

import heapq
import itertools
import random
from dataclasses import dataclass, replace
from typing import Callable

DIRECTIONS = ("to_gcs", "from_gcs")


@dataclass(frozen=True)
class FaultSettings:
    """Faults of one direction of one vehicle's link.

    loss, duplicate, reorder: probabilities in [0, 1] per datagram.
    latency_ms, jitter_ms, reorder_hold_ms: milliseconds of wall-clock time.
    silent: drop everything (a dead radio in that direction).
    """

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    reorder_hold_ms: float = 30.0
    silent: bool = False

    def __post_init__(self):
        for name in ("loss", "duplicate", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"fault {name} must be a probability in [0, 1], got {v!r}")
        for name in ("latency_ms", "jitter_ms", "reorder_hold_ms"):
            v = getattr(self, name)
            if v < 0:
                raise ValueError(f"fault {name} must be >= 0 ms, got {v!r}")

    def updated(self, **changes) -> "FaultSettings":
        """A copy with ``changes`` applied (unknown names raise TypeError)."""
        return replace(self, **changes)


@dataclass
class PipeStats:
    """Datagram counters of one pipe, and the shortest / longest delay it gave one (ms, None
    before the first delayed datagram)."""

    offered: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    delivered: int = 0
    min_delay_ms: float | None = None
    max_delay_ms: float | None = None

    def note_delay(self, delay_s: float) -> None:
        """One datagram scheduled ``delay_s`` after it was offered."""
        ms = delay_s * 1000.0
        self.min_delay_ms = ms if self.min_delay_ms is None else min(self.min_delay_ms, ms)
        self.max_delay_ms = ms if self.max_delay_ms is None else max(self.max_delay_ms, ms)


class FaultyPipe:
    """Delays, drops, duplicates and reorders datagrams before handing them to ``deliver``.

    Time is wall-clock seconds from the ``now`` arguments (the fleet's monotonic clock).
    ``offer`` delivers at once when the computed delay is zero and nothing is queued ahead;
    otherwise the datagram waits in a heap until :meth:`run_due` is called at or after its time.
    """

    def __init__(self, deliver: Callable[[bytes], None], seed_material: str,
                 settings: FaultSettings | None = None):
        self._deliver = deliver
        self._rng = random.Random(seed_material)
        self.settings = settings or FaultSettings()
        self._heap: list[tuple[float, int, bytes]] = []
        #: called with the pipe when it queues a datagram (the fleet's loop then watches it)
        self.on_queue: Callable[["FaultyPipe"], None] | None = None
        self._counter = itertools.count()
        self.stats = PipeStats()

    @property
    def settings(self) -> FaultSettings:
        """The faults applied from now on."""
        return self._settings

    @settings.setter
    def settings(self, value: FaultSettings) -> None:
        self._settings = value
        self._clean = not (value.silent or value.loss or value.duplicate or value.reorder
                           or value.latency_ms or value.jitter_ms)

    @property
    def idle(self) -> bool:
        """No faults and nothing queued: :meth:`offer` would deliver at once without drawing a
        random number, so :meth:`pass_by` is the same as offering (and delivering nothing)."""
        return self._clean and not self._heap

    def pass_by(self) -> None:
        """Count one datagram as offered and delivered, when the receiver would ignore it
        anyway (only while :attr:`idle`: the random draws are the same as :meth:`offer`'s)."""
        self.stats.offered += 1
        self.stats.delivered += 1

    def _delay_s(self) -> float:
        s = self.settings
        d = s.latency_ms
        if s.jitter_ms:
            d += self._rng.uniform(-s.jitter_ms, s.jitter_ms)
        return max(0.0, d) / 1000.0

    def offer(self, data: bytes, now: float) -> None:
        """Put one datagram into the pipe at wall time ``now`` (s)."""
        s = self.settings
        self.stats.offered += 1
        if s.silent or (s.loss and self._rng.random() < s.loss):
            self.stats.dropped += 1
            return
        copies = 1
        if s.duplicate and self._rng.random() < s.duplicate:
            copies = 2
            self.stats.duplicated += 1
        for _ in range(copies):
            delay = self._delay_s()
            if s.reorder and self._rng.random() < s.reorder:
                delay += s.reorder_hold_ms / 1000.0
                self.stats.reordered += 1
            if delay <= 0.0 and not self._heap:
                self.stats.delivered += 1
                self._deliver(data)
            else:
                self.stats.note_delay(delay)
                heapq.heappush(self._heap, (now + delay, next(self._counter), data))
                if self.on_queue is not None:
                    self.on_queue(self)

    def next_due(self) -> float | None:
        """Wall time (s) of the next queued delivery, or None."""
        return self._heap[0][0] if self._heap else None

    def run_due(self, now: float) -> None:
        """Deliver every queued datagram due at or before ``now`` (s)."""
        while self._heap and self._heap[0][0] <= now:
            _, _, data = heapq.heappop(self._heap)
            self.stats.delivered += 1
            self._deliver(data)

    def clear(self) -> None:
        """Forget queued datagrams (a reboot loses what was in flight in the radio)."""
        self._heap.clear()
