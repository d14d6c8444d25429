"""The clock the mock vehicles live by: the wall clock, minus the time the fleet was paused.

Everything a vehicle times (simulated flight time ``sim_s = (now - boot) * speedup`` and with it
``time_boot_ms`` and the telemetry streams, the mission protocol's re-request and stall timers,
the boot window, ``ready_s`` / ``home_set_s``, a reboot's downtime) reads :meth:`VehicleClock.now`.
While paused it stands still; after :meth:`VehicleClock.resume` it goes on from where it stood,
so a paused flight continues exactly as if the pause had not been.  What keeps a link up runs
on the wall clock whatever the pause: the sockets, the fault pipes' latency, HEARTBEAT at 1 Hz.
"""
from __future__ import annotations

import time
from typing import Callable


class VehicleClock:
    """Seconds of ``wall`` (default ``time.monotonic``) not spent paused; pauses nest."""

    def __init__(self, wall: Callable[[], float] = time.monotonic):
        self.wall = wall
        self._paused_s = 0.0           # wall seconds spent in finished pauses
        self._since: float | None = None  # wall time the current pause began
        self._depth = 0

    @property
    def paused(self) -> bool:
        """True between :meth:`pause` and the matching :meth:`resume`."""
        return self._depth > 0

    def now(self) -> float:
        """Vehicle seconds: the wall clock less every pause (frozen while paused)."""
        wall = self._since if self._since is not None else self.wall()
        return wall - self._paused_s

    def pause(self) -> float:
        """Stop the clock (a nested pause only counts); returns the vehicle time it stands at."""
        if self._depth == 0:
            self._since = self.wall()
        self._depth += 1
        return self.now()

    def lose(self, seconds: float) -> None:
        """Let ``seconds`` of wall time pass without the vehicles (a starved thread that could not
        run them): the clock goes on from where it stood that long ago.  Ignored while paused."""
        if self._depth == 0 and seconds > 0:
            self._paused_s += seconds

    def resume(self) -> float:
        """Undo one :meth:`pause`; the last one restarts the clock where it stood.  Returns the
        vehicle time."""
        if self._depth == 0:
            raise RuntimeError("resume() without pause()")
        self._depth -= 1
        if self._depth == 0:
            self._paused_s += self.wall() - self._since
            self._since = None
        return self.now()
