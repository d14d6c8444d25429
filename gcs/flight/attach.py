"""Vehicles already flying the plan's missions: a replay joins them where they are instead of
starting them again (an earlier replay stopped with ``--on-stop continue`` or ``loiter``, a
mission started from a transmitter or another ground station).

:func:`judge_airborne` decides for one armed vehicle from what it holds (its mission downloaded,
compared with the plan's by :func:`gcs.mission.verify.compare_mission`, the rules of what the
firmware keeps) and where it is (its MISSION_CURRENT): the plan's mission with its goal still
ahead is a :class:`Joining` (followed from its current item and its own time, not re-armed, not
uploaded again); any other is a reason it cannot be joined, said in one line
(:mod:`gcs.flight.landing` then brings a copter home first, and refuses a plane).  Pure.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..mission.items import Mission
from ..mission.verify import Firmware, compare_mission, summary
from .commands import _mode_cmd, goal_seq

__all__ = ["Joining", "judge_airborne", "JoinMixin"]


@dataclass(frozen=True)
class Joining:
    """An armed vehicle flying the plan's mission, found before a replay.

    ``seq``: its current item then; ``mode``: its mode then (not AUTO: it is put back in AUTO,
    from that item); ``time_s`` and ``position`` (lat degE7, lon degE7, alt m AMSL): its time
    (``time_boot_ms`` / 1000) and where it was; ``start_s``: its time at the plan's t = 0 (set by
    the replay from where it is on its planned path: :func:`gcs.app.joining.with_start`; None: its
    time when joined)."""

    sysid: int
    seq: int
    total: int
    mode: str
    kind: str
    time_s: float | None = None
    position: tuple[int, int, float] | None = None
    start_s: float | None = None

    def upload_line(self) -> str:
        """What an upload (``gcs fly``) says of it."""
        return (f"UAV {self.sysid} ({self.kind}) is flying this plan's mission already (item {self.seq}/{self.total - 1}, "
                f"mode {self.mode}): not uploaded again")

    def line(self) -> str:
        how = "followed as it flies" if self.mode == "AUTO" else f"put back in AUTO from there (it was in {self.mode})"
        return (f"UAV {self.sysid} ({self.kind}) is flying this plan's mission (item {self.seq}/{self.total - 1}): "
                f"joined, not started again; {how}; its checks are judged from where it joined")


def judge_airborne(sysid: int, mission: Mission, held, firmware: Firmware, current_seq: int | None,
                   mode: str, kind: str, complete: bool = False) -> tuple[Joining | None, str]:
    """(the :class:`Joining`, "") for an armed vehicle that flies ``mission`` with its goal still
    ahead, else (None, why not: one clause).  ``held``: the items downloaded from it (None: the
    download failed); ``current_seq``: its MISSION_CURRENT seq (None: not heard); ``complete``:
    its MISSION_CURRENT says the mission is complete (MISSION_STATE_COMPLETE)."""
    if held is None:
        return None, "its mission could not be read"
    diffs = compare_mission(mission.items, tuple(held), firmware)
    if diffs:
        return None, f"it flies another mission than this plan's ({summary(diffs)})"
    if current_seq is None:
        return None, "it flies this plan's mission but did not say which item (no MISSION_CURRENT)"
    goal = goal_seq(mission)
    if current_seq > goal or complete:
        return None, f"it has finished this plan's mission (item {current_seq}/{len(mission) - 1}, past its goal)"
    return Joining(sysid, current_seq, len(mission), mode, kind), ""


class JoinMixin:
    """The join of a :class:`gcs.flight.vehicle_run.VehicleRun` (``self.join`` a :class:`Joining`):
    needs its ``log``, ``queue``, ``hb``, ``_goto``, ``route_t0`` and phases."""

    def _begin_join(self, now: float) -> None:
        """Flying its mission already (gcs.flight.attach): AUTO where it is in another mode (from
        its current item, confirmed by HEARTBEAT), nothing else; not armed or started again."""
        auto = self.join.mode == "AUTO" or self.log.mode == "AUTO"
        self.queue = [] if auto or self.hb is None else [_mode_cmd(self.sysid, self.hb, "AUTO")]
        self._goto(self._PHASE_STARTING, now)

    def _joined(self, now: float) -> None:
        """Followed from here: its track's t = 0 is its time at the plan's start (the join's
        ``start_s``, else now), its take-off and start-delay hold behind it if its item is past them."""
        log, j = self.log, self.join
        log.samples[:-1] = []  # its track begins here (before: where it waited to be joined)
        log.start_s = j.start_s if j.start_s is not None else log.last_time_s
        log.joined_s = log.last_time_s
        log.started_wall = self.start_ack_wall = now
        log.current_seq = max(log.current_seq, j.seq)
        if 0 <= log.takeoff_seq < j.seq:
            log.takeoff_end_s = log.last_time_s
        if 0 <= log.hold_seq < j.seq - 1:
            log.hold_end_s = log.last_time_s
        self.route_t0 = (log.last_time_s or 0.0) - (log.start_s or 0.0)  # its mean speed from here
        self.phase = self._PHASE_FLYING

