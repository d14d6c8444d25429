"""``--trace`` of bench/upload_bench.py: each transfer a VehicleJob begins (its phase, when, the
op) noted by wrapping ``VehicleJob._begin`` and ``VehicleJob.start`` (a bench instrument only),
and per trial each transfer's seconds, re-sends and how it ended."""
from __future__ import annotations

from gcs.link.job import VehicleJob
from gcs.link.phases import JobPhase

__all__ = ["install", "on", "print_trial"]

_ROWS: list | None = None  # (sysid, phase, start s, op) of every transfer begun, once installed


def install() -> None:
    """Note every transfer from now on."""
    global _ROWS
    if _ROWS is None:
        _ROWS = []
        VehicleJob._begin = _traced_begin(VehicleJob._begin)
        VehicleJob.start = _traced_start(VehicleJob.start)


def on() -> bool:
    return _ROWS is not None


def _traced_begin(begin):
    def wrapped(job, op, phase, now):
        _ROWS.append((job.sysid, phase, now, op))
        return begin(job, op, phase, now)
    return wrapped


def _traced_start(start):
    """The backup download begun with discovery is a transfer too."""
    def wrapped(job, now):
        out = start(job, now)
        if job.early is not None:
            _ROWS.append((job.sysid, JobPhase.BACKUP, now, job.early))
        return out
    return wrapped


def print_trial(t0: float, reps, sysids) -> None:
    """Per vehicle: each transfer's seconds (to the next one or the report), its re-sends
    (our timer fired) and how it ended; then forget them."""
    for s in sysids:
        rows = [r for r in _ROWS if r[0] == s]
        end = t0 + reps[s].seconds
        for i, (_, phase, start, op) in enumerate(rows):
            stop = rows[i + 1][2] if i + 1 < len(rows) else end
            print(f"    UAV {s} {phase.value:13s} {start - t0:6.2f} +{stop - start:5.2f} s, "
                  f"{op.retries:4d} re-sends: {op.message}")
    _ROWS.clear()
