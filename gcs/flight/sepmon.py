"""The separation monitor of a flight (issue 21, item 2): from the telemetry the flight already
receives it predicts every pair's distance against d_ss(t) over the next minute and, when a
breach is predicted, acts before it happens; each action confirmed by the vehicle, told in one
line and kept in :attr:`SeparationMonitor.actions`.

:class:`SeparationMonitor` is polled by the flight's fleet operation
(:class:`gcs.flight.fleet.FleetFlight`) with the vehicles' runs
(:class:`gcs.flight.vehicle_run.VehicleRun`), in the session's one loop; its commands go into
each run's command queue (:mod:`gcs.link.command_op`), so there is no loop or socket of its own.
Every ``tick_s`` of the fleet's time (the latest vehicle time since the start):

1. **predict**: each flying vehicle's :class:`gcs.flight.predict.Motion` from its last
   GLOBAL_POSITION_INT (position, speed over the ground), its current mission item
   (MISSION_CURRENT) and the mission's positional items after it; a vehicle whose speed command
   is still taking effect at the ground speed it was given, a held one held;
2. **act** on the earliest predicted breach (within d_ss(t) + ``margin_m``) whose vehicles have
   nothing pending, by :func:`gcs.flight.avoid.choose`: DO_CHANGE_SPEED (confirmed by its ACK),
   a hold where the vehicle is (DO_REPOSITION there, GUIDED: a plane circles, a copter hovers;
   confirmed by its ACK) or on a free layer, then back to AUTO once its way on is clear (mode
   confirmed by HEARTBEAT: the mission goes on from its current item);
3. **hand back**: a vehicle the monitor commanded is kept from its schedule keeper
   (:mod:`gcs.flight.schedule`) until the speed the keeper wants is predicted clear; then the
   keeper has it again.

Times: fleet seconds since the start; positions km in the scenario's local frame.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..dialect import MAV
from ..link.command_op import CommandOp, ModeOp
from ..mission.geodesy import local_to_latlon_e7
from .avoid import Action, AvoidSettings, choose
from .predict import Motion, alternatives, conflicts, held, margin_until, with_speed
from .sepmon_state import PredictionMixin, _own, _Veh
from .vehicle_run import RunPhase



@dataclass(frozen=True)
class MonitorSettings:
    """The monitor's tunables (fleet seconds); ``avoid`` what it predicts and may do."""

    avoid: AvoidSettings = AvoidSettings()
    tick_s: float = 1.0     # between two predictions
    tick_wall_s: float = 0.1   # ... and at least this many wall seconds (a sped-up flight: every 10 s at 100x)
    settle_s: float = 8.0   # a speed command's time to take effect before it is judged by telemetry
    report_s: float = 30.0  # a breach no action can prevent is told again after this long


@dataclass
class SeparationAction:
    """One action: fleet time decided (s), vehicle, ``kind`` (speed, hold, layer, resume, keeper,
    none), the line told, the pair and breach that caused it, and the vehicle's answer."""

    t_s: float
    sysid: int
    kind: str
    text: str
    pair: tuple[int, int] = ()
    ok: bool | None = None  # None: no answer yet (or nothing commanded)
    answer: str = ""
    breach_s: float = math.nan  # when the breach it acts on was predicted to begin

    def to_dict(self) -> dict:
        return {"t_s": round(self.t_s, 1), "sysid": self.sysid, "kind": self.kind, "text": self.text,
                "pair": list(self.pair), "ok": self.ok, "answer": self.answer,
                "breach_s": None if math.isnan(self.breach_s) else round(self.breach_s, 1)}


class SeparationMonitor(PredictionMixin):
    """Predicts and acts (module docstring).  ``scenario``, ``plan`` (d_ss(t) on its schedule),
    ``missions`` {sysid: Mission} (a re-planner's, when given, replace them as it swaps); ``say``
    is told each action's line once the vehicle answered; ``pause``: an in-process mock fleet
    (``pause()`` / ``resume()``), whose time stands still while the monitor chooses an action,
    as a lock-stepped simulator's would (real vehicles fly on: the choice takes milliseconds)."""

    def __init__(self, scenario, plan, missions: dict, settings: MonitorSettings = MonitorSettings(),
                 say: Callable[[str], None] | None = None, dynamic=None, pause=None):
        c = scenario.constraints
        self.scenario, self.st, self.say, self.dynamic = scenario, settings, say, dynamic
        self.missions = dict(missions)
        T = max(vp.arrival_s for vp in plan.vehicles)
        self.t_lm_s, self.D_km, self.d_km = c.final_phase_fraction * T, c.safe_distance_km, c.final_safe_distance_km
        self.arrival_s = {vp.sysid: vp.arrival_s for vp in plan.vehicles}
        self.veh = {s: _Veh() for s in missions}
        self.avoid = dataclasses.replace(settings.avoid, margin_until_s=self.t_lm_s)
        self._item_cache: dict = {}
        self.actions: list[SeparationAction] = []
        self.next_s = self.next_wall = -math.inf
        self.told: dict[tuple, float] = {}  # pair -> fleet time its "no action" was told
        self.pause, self._paused_at = pause, 0.0

    def _margin(self, m: float):
        """``m`` metres of margin (as km) until T_lm, the final margin after (in the final phase the
        plan itself brings the vehicles to their goals d apart: the monitor acts where the replay's
        check would fail)."""
        return margin_until(m / 1000.0, self.t_lm_s, self.st.avoid.final_margin_m / 1000.0)

    def dss_km(self, t) -> np.ndarray:
        """d_ss(t) (eq. 2) at fleet times ``t``: D until T_lm, d after."""
        return np.where(np.asarray(t, float) <= self.t_lm_s, self.D_km, self.d_km)

    # ------------------------------------------------------------------------- the loop
    def poll(self, now: float, runs: dict) -> None:
        for s, v in self.veh.items():
            if v.op is not None and v.op.done:
                self._answered(s, v, runs[s])
        t = self._fleet_time(runs)
        dyn = self.dynamic
        if t is None or t < self.next_s or now < self.next_wall or \
                dyn is not None and (dyn._job is not None or dyn._swapping is not None):
            return  # (a re-plan around a threat is under way: it re-times the fleet itself)
        self.next_s, self.next_wall = t + self.st.tick_s, now + self.st.tick_wall_s
        motions = {s: m for s, r in runs.items() if (m := self.motion(r, t)) is not None}
        held_up = self._uncertain(motions, runs)
        skip = frozenset((a, b) for a in motions for b in motions if a < b and runs[a].log.arrived
                         and runs[b].log.arrived) | self._goal_pairs(motions, runs, t)
        for s, v in self.veh.items():
            if s in motions and v.op is None:
                self._follow_up(s, v, runs[s], motions, t, skip)
        found = conflicts(motions, t, self.st.avoid.horizon_s, self.dss_km, self._margin(self.st.avoid.margin_m), skip=skip)
        todo = [c for c in found if not any(self.veh[s].op is not None or t < self.veh[s].since_s + self.st.settle_s
                                            for s in c.pair)]  # (an action under way is judged once it took effect)
        if todo:
            self._hold_time(True, now, runs)  # an in-process mock stands still while the monitor thinks
            try:
                self._avoid(todo, motions, runs, t, skip, held_up)
            finally:
                self._hold_time(False, now + time.monotonic() - self._paused_at, runs)

    def _avoid(self, todo, motions, runs, t: float, skip, held_up) -> None:
        for c in todo:
            if any(self.veh[s].op is not None for s in c.pair):
                continue  # acted on in this round already
            rooms = {s: self.room(runs[s], alternatives(motions[s])[0], t, s in held_up,
                                  s not in held_up and len(alternatives(motions[s])) > 1) for s in c.pair}
            a = choose(c, motions, rooms, t, self.avoid, self.dss_km, skip)
            if a is None:
                self._no_action(c, t)
                continue
            base = alternatives(motions[a.sysid])[0]
            self._act(a, runs[a.sysid], base, t)
            motions[a.sysid] = self._acted(a, base, runs[a.sysid])

    def _hold_time(self, on: bool, now: float, runs) -> None:
        """Stop (``on``) or restart the vehicles' time, where a ``pause`` was given (an in-process
        mock fleet), and tell the runs, whose wall clocks then leave the pause out."""
        if self.pause is None:
            return
        if on:
            self._paused_at = time.monotonic()
            self.pause.pause()
        else:
            self.pause.resume()
        for r in runs.values():
            (r.hold_time if on else r.release_time)(now)

    def _goal_pairs(self, motions, runs, t: float) -> frozenset:
        """Pairs of a vehicle at its goal and one whose own goal is within d_ss of it (+ the
        circle it flies there): the plan put their goals so; no action but never arriving would
        keep them apart, so they are not acted on (told once; the replay's checks judge them)."""
        out = set()
        for a, ma in motions.items():
            if not runs[a].log.arrived:
                continue
            for b, mb in motions.items():
                mb = alternatives(mb)[0]
                if b == a or runs[b].log.arrived or not len(mb.route_km):
                    continue
                gap = float(np.linalg.norm(mb.route_km[-1] - np.asarray(alternatives(ma)[0].pos_km)))
                if gap < float(self.dss_km(t + 1e6)) + self._radius(runs[a]) + self._radius(runs[b]) + \
                        self.st.avoid.margin_m / 1000.0:
                    pair = (min(a, b), max(a, b))
                    out.add(pair)
                    if pair not in self.told:
                        self.told[pair] = math.inf
                        self._record(SeparationAction(t, b, "none", f"UAV {b}'s goal is {1000 * gap:.0f} m from UAV {a} "
                                                      f"circling at its own: the plan's goals, no action", pair))
        return frozenset(out)

    def _fleet_time(self, runs) -> float | None:
        ts = [r.log.last_time_s - r.log.start_s for r in runs.values()
              if r.phase is RunPhase.FLYING and r.log.start_s is not None and r.log.last_time_s is not None]
        return max(ts) if ts else None

    # ------------------------------------------------------------------------- acting
    def _act(self, a: Action, run, m: Motion, t: float) -> None:
        s, v, c = a.sysid, self.veh[a.sysid], a.conflict
        other = c.pair[0] if c.pair[1] == s else c.pair[1]
        why = f"to keep clear of UAV {other}: {c.text()}"
        if a.kind == "speed":
            k = run.schedule
            old = k.cmd_m_s if k is not None else None
            text = f"UAV {s}: speed {a.cmd_m_s:.1f} m/s" + (f" (was {old:.1f})" if old is not None else "") + f" {why}"
            op = CommandOp(s, MAV.MAV_CMD_DO_CHANGE_SPEED, [run.speed_type, a.cmd_m_s, -1, 0],
                           f"separation: speed {a.cmd_m_s:.1f} m/s", optional=True)
            if k is not None:
                k.cmd_m_s = a.cmd_m_s
            run.log.speed_commands.append((_own(run), a.cmd_m_s))
            v.mode, v.ground_m_s = "speed", a.ground_m_s
        else:
            z = m.pos_km[2] if a.z_km is None else a.z_km
            lat, lon = local_to_latlon_e7(m.pos_km[0], m.pos_km[1], self.scenario.origin)
            _, _, alt, rel = run.log.samples[-1][1:]
            rel_m = rel + 1000.0 * (z - m.pos_km[2])
            where = "where it is" if a.kind == "hold" else f"at {rel_m:.0f} m above home ({1000 * (z - m.pos_km[2]):+.0f} m)"
            text = f"UAV {s}: hold {a.hold_s:.0f} s {where} {why}"
            op = CommandOp(s, MAV.MAV_CMD_DO_REPOSITION, [-1.0, MAV.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0,
                                                          math.nan, int(lat) / 1e7, int(lon) / 1e7, rel_m],
                           "separation: hold (DO_REPOSITION)", optional=True, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
            v.mode, v.until_s, v.hold_at = "hold", t + a.hold_s, (m.pos_km[0], m.pos_km[1], z)
            v.hold_from_s = t
            v.holds.append([_own(run), math.inf])
        self._send(run, v, op, SeparationAction(t, s, a.kind, text, c.pair, breach_s=c.first_s), t)
        run.keeper_paused = True

    def _acted(self, a: Action, m: Motion, run) -> Motion:
        if a.kind == "speed":
            return with_speed(m, a.ground_m_s)
        return held(m, a.hold_s, self._radius(run), a.z_km, self.scenario.vehicle(run.sysid).max_climb_m_s)

    def _send(self, run, v: _Veh, op: CommandOp, action: SeparationAction, t: float) -> None:
        run.queue.append(op)
        v.op, v.action, v.since_s = op, action, t
        self.actions.append(action)

    def _answered(self, s: int, v: _Veh, run) -> None:
        op, a = v.op, v.action
        v.op = None
        a.ok, a.answer = op.ok, op.message
        self._tell(f"t = {a.t_s:.0f} s  {a.text} ({'confirmed' if op.ok else 'NOT confirmed'}: {op.message})")
        if op.ok:
            if a.kind == "resume":
                v.mode = "speed"  # back in AUTO: kept from its keeper until the keeper's wish is clear
                v.holds[-1][1] = _own(run)
            return
        if a.kind == "resume":
            v.mode, v.until_s = "hold", a.t_s + self.st.avoid.hold_step_s  # still held: ask again later
        else:
            v.mode = "free"
            run.keeper_paused = False
            if a.kind in ("hold", "layer"):
                v.holds[-1][1] = _own(run)

    def _follow_up(self, s, v: _Veh, run, motions, t: float, skip) -> None:
        """A held vehicle whose hold is over goes back to AUTO once its way on is clear (else the
        hold is lengthened); a commanded one is handed back to its keeper once the keeper's speed is
        clear, and a speed the vehicle does not make is taken as its cap."""
        st = self.st.avoid
        window = st.horizon_s + st.check_s
        if v.mode == "hold" and t >= v.until_s:
            on = Motion(s, t, motions[s].pos_km, motions[s].route_km, self._cmd_ground(run), motions[s].waits_s)
            trial = {**motions, s: on}
            if conflicts(trial, t, window, self.dss_km, self._margin(st.margin_m), only=s, skip=skip) and \
                    t - v.hold_from_s < st.max_hold_s:
                v.until_s = t + st.hold_step_s
                return
            op = ModeOp(s, run.hb.type, "AUTO", autopilot=run.hb.autopilot)
            self._send(run, v, op, SeparationAction(t, s, "resume", f"UAV {s}: back to AUTO after its hold "
                                                                    f"({t - v.hold_from_s:.0f} s), its way on clear"), t)
            motions[s] = on
            v.mode = "resume"
        elif v.mode == "speed" and t >= v.since_s + self.st.settle_s:
            self._hand_back(s, v, run, motions, t, skip)

    def _hand_back(self, s, v: _Veh, run, motions, t: float, skip) -> None:
        st = self.st.avoid
        measured = motions[s].speed_m_s
        if v.ground_m_s is not None and measured < 0.85 * v.ground_m_s:
            v.cap_m_s = measured  # it does not make the speed it was given (a fault, the wind)
        v.ground_m_s = None
        k = run.schedule
        if k is None:
            return
        want = self._wanted(run)
        if want is None:
            want = k.cmd_m_s
        trial = {**motions, s: with_speed(motions[s], min(want * k.ratio, v.cap_m_s))}
        clear = self._margin(max(st.clear_m, st.margin_m))  # (as an action is chosen: no hand-back and take-back)
        if not conflicts(trial, t, st.horizon_s + st.check_s, self.dss_km, clear, only=s, skip=skip):
            v.mode = "free"
            run.keeper_paused = False
            k.last_s = None
            self._record(SeparationAction(t, s, "keeper", f"UAV {s}: back to its schedule keeper "
                                                          f"({want:.1f} m/s predicted clear of the others)", (), True))

    def _no_action(self, c, t: float) -> None:
        if t - self.told.get(c.pair, -math.inf) < self.st.report_s:
            return
        self.told[c.pair] = t
        a, b = c.pair
        self._record(SeparationAction(t, a, "none", f"no action keeps UAV {a} and UAV {b} apart: {c.text()}",
                                      c.pair))

    def _record(self, a: SeparationAction) -> None:
        self.actions.append(a)
        self._tell(f"t = {a.t_s:.0f} s  {a.text}")

    def _tell(self, line: str) -> None:
        if self.say is not None:
            self.say(line)

    def hold_windows(self) -> dict[int, list[tuple[float, float]]]:
        """{sysid: [(from, to)]}: when each vehicle was held by the monitor, in its own seconds
        since its start (to inf: held when the flight ended)."""
        return {s: [(a, b) for a, b in v.holds] for s, v in self.veh.items() if v.holds}
