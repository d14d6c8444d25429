"""Threats that appear in flight: re-plan at each threat's ``known_s`` and swap the missions of the
flying vehicles (issue 10), driven from :func:`gcs.flight.control.fly_missions`' receive loop.

:class:`ThreatResponder` is polled with the vehicles' runs.  The fleet's time is the smallest
time flown (vehicle seconds since each one's start, the plan's t) of the vehicles in flight.
When it passes a threat's ``known_s``:

1. **states**: each vehicle's last GLOBAL_POSITION_INT in the scenario's local frame (km), its
   ground speed and course (vx, vy), and the vertex of its current path it flies to
   (MISSION_CURRENT through :func:`gcs.mission.resume.nav_vertex_index`).  The state is
   *predicted* ``latency`` vehicle seconds ahead along its path (re-planning and the swap take
   wall time, in which a sped-up vehicle flies on), and the new path's first leg keeps its
   course for at least as long again (``lead_s`` of planner.replan), so the resume item is ahead
   of the vehicle when the new mission becomes active.  The prediction is at most half of
   the time until a vehicle flying on along its path first meets a known threat (exact, a moving
   one's motion counted), and the re-plan avoids each moving threat grown by its speed times the
   predicted states' timing error (:mod:`gcs.flight.prediction`).
2. **re-plan** (planner.replan with every threat known by then) in a worker process, so the
   loop keeps receiving telemetry and the re-plan does not share the loop's (and an in-process
   mock's) interpreter lock.  When it comes back too late (a vehicle already past the new
   path's first leg) it is re-planned from fresh states with the latency measured.
3. **swap** (``swap(dispatcher, {sysid: (mission, resume_seq)}, old, hold_at)`` registers the
   swaps with the flight's own loop and returns a batch with ``done`` and ``reports`` {sysid:
   report with ``ok``, ``message``, ``seconds``}: :func:`gcs.link.swap.start_swaps` in a replay;
   telemetry keeps coming while it runs, the swapped vehicles' mission progress held back until
   their new mission is theirs), all re-planned vehicles at once: each one's resume mission
   (:func:`gcs.mission.resume.resume_mission`), its goal and schedule handed to its
   :class:`gcs.flight.vehicle_run.VehicleRun`.  A vehicle that must hold gets a loiter mission at
   its hold circle.  A failed swap leaves the vehicle on its old mission (the swap restores it,
   or holds it at a safe point when even that fails) and :attr:`messages` says so.

Reaction (per event): from ``known_s`` to the moment every new mission is active, in vehicle
seconds (the slowest vehicle's own time at its swap's end minus known_s) and wall seconds.
"""
from __future__ import annotations

import dataclasses
import importlib
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from ..mission.geodesy import home_z_km, latlon_e7_to_local, local_to_latlon_e7
from ..mission.resume import nav_vertex_index, resume_mission
from .prediction import MARGIN_KM, MIN_LEAD_S, advance_along, grown_for_prediction
from .threat_events import ReplanEvent, SwapRecord
from .vehicle_run import RunPhase

INITIAL_LATENCY_WALL_S = 2.0  # a first guess of re-plan + swap wall time, replaced by measurement
REPLAN_ATTEMPTS = 3


def _warm() -> None:
    import planner.replan  # noqa: F401  (the worker imports numpy and the planner once, early)


def _worker() -> ProcessPoolExecutor | None:
    """One worker process for planner.replan (a fresh interpreter: no lock or thread of this
    process copied), started and warmed now so the first re-plan does not pay for the imports.
    It runs beside the receive loop and the in-process mock, not under their GIL; a dead worker
    (BrokenProcessPool) falls back to a thread of this process (see _start_job)."""
    try:
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        pool.submit(_warm)
        return pool
    except (OSError, ValueError):
        return None


class ThreatResponder:
    """Re-plans and swaps at each threat's known_s (module docstring).  ``plan``: the plan the
    vehicles took off with; ``missions``: what they fly; ``swap``: the swap call; ``replan``:
    planner.replan (injectable); ``pause``: the in-process mock fleet (anything with ``pause()`` /
    ``resume()`` of the vehicles' time), whose time then stands still from a threat's known_s
    until the swaps are done (the mock answers uploads and MISSION_SET_CURRENT while paused), as
    a lock-stepped simulator does, so the re-plan and the swap cost no flight time whatever the
    speed-up and the load; real vehicles fly on, and their state is predicted ahead by the
    measured latency instead."""

    def __init__(self, scenario, plan, missions: dict, *, swap, replan=None, threats=None, pause=None):
        # the module (planner.replan is also the function), imported here: a flight without
        # threats never loads the planner (scipy)
        rp = importlib.import_module("planner.replan")
        self.scenario, self.first, self.plan = scenario, plan, plan
        self.missions = dict(missions)
        self.swap = swap
        self.replan = replan or rp.replan
        self.rp = rp
        self.threats = list(scenario.threats if threats is None else threats)
        times = sorted({t.known_s for t in self.threats})
        self.events = [ReplanEvent(k, [t.ident for t in self.threats if t.known_s == k]) for k in times]
        self.start_s = {vp.sysid: 0.0 for vp in plan.vehicles}   # absolute start of each current path
        self.index_map = {s: nav_vertex_index(m, plan.vehicle(s).path_km, scenario) for s, m in missions.items()}
        self.messages: list[str] = []
        self.arrival_abs = {vp.sysid: vp.arrival_s for vp in plan.vehicles}  # s after take-off
        self.latency_wall_s = INITIAL_LATENCY_WALL_S
        self.swap_wall_s = 0.5
        self.pool = (_worker() if replan is None else None) or ThreadPoolExecutor(1)
        self._job = None
        self._swapping: dict | None = None  # the swaps under way: batch, event, re-plan, records
        self._event_i = 0
        self._known_wall = None
        self.held: dict = {}
        self.pause = pause
        self._paused = False
        self._held_runs: list = []

    # ---------------------------------------------------------------------------- the loop
    def absolute_plan(self):
        """The plan flown at the end with every vehicle's ``arrival_s`` its absolute arrival
        (s after take-off; a re-planned path's own arrival_s counts from its re-plan) and the
        spread the last re-plan reported: what the checks compare the flight with."""
        vs = tuple(dataclasses.replace(vp, arrival_s=self.arrival_abs.get(vp.sysid, vp.arrival_s))
                   for vp in self.plan.vehicles)
        return dataclasses.replace(self.plan, vehicles=vs)

    def close(self) -> None:
        """The flight is over: an event still open is reported as such; the worker stops."""
        for ev in self.events[self._event_i:]:
            current = ev is self.events[self._event_i]
            why = ("the swap was still running when the flight ended" if current and self._swapping else
                   "the re-plan was still running when the flight ended" if current and self._job else
                   "the flight ended before this threat became known")
            ev.message = ev.message or why
            self.messages.append(f"threat(s) {', '.join(ev.threats)} known at {ev.known_s:g} s: {ev.message}")
        self._event_i = len(self.events)
        self._hold(False, time.monotonic())
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = None

    def fleet_time(self, runs) -> float | None:
        """Smallest vehicle time flown since start over the vehicles in flight (None: not all flying)."""
        ts = []
        for r in runs.values():
            lg = r.log
            if r.phase is not RunPhase.FLYING or lg.start_s is None or lg.last_time_s is None:
                return None
            ts.append(lg.last_time_s - lg.start_s)
        return min(ts) if ts else None

    def poll(self, now: float, runs: dict, dispatcher) -> None:
        if self._swapping is not None:
            if self._swapping["batch"].done:
                self._swaps_done(now, runs)
            return
        if self._event_i >= len(self.events):
            return
        ev = self.events[self._event_i]
        t = self.fleet_time(runs)
        if self._job is None:
            if t is None or t < ev.known_s:
                return
            self._known_wall = self._known_wall or now
            self._start_job(ev, t, runs, now)
            return
        if not self._job["future"].done():
            return
        self._finish_job(ev, now, runs, dispatcher)

    def _rate(self, runs) -> float:
        rates = [r.log.speedup for r in runs.values() if r.log.speedup]
        return min(rates) if rates else max(r.st.speedup for r in runs.values())

    def _start_job(self, ev: ReplanEvent, t: float, runs, now: float) -> None:
        known = [th for th in self.threats if th.known_s <= t]  # what the ground station knows now
        # vehicle s until the new missions are active: the re-plan and the swap, or none where the
        # vehicles' time stands still from now until the swap is done (an in-process mock)
        wall = 0.0 if self.pause is not None else self.latency_wall_s
        latency = min(wall * self._rate(runs), self._latency_cap(runs, t, known))
        states = {s: self._state(r, t, latency) for s, r in runs.items()}
        lead = max(MIN_LEAD_S, latency)
        args = (self.scenario, self.plan, t + latency, states, grown_for_prediction(known, latency))
        kw = dict(lead_s=lead, margin_km=MARGIN_KM, arrival_abs_s=dict(self.arrival_abs))
        try:
            fut = self.pool.submit(self.replan, *args, **kw)
        except BrokenProcessPool:  # no worker process (e.g. a script without a __main__ guard)
            self.pool = ThreadPoolExecutor(1)
            fut = self.pool.submit(self.replan, *args, **kw)
        self._hold(True, now, runs)
        job = {"t_s": t + latency, "wall0": time.monotonic(), "future": fut}
        ev.attempts += 1
        self._job = job

    def _hold(self, on: bool, now: float, runs=None) -> None:
        """Stop (``on``) or restart the vehicles' time, where a ``pause`` was given, and tell the
        runs (whose wall clocks then leave the pause out); idempotent."""
        if self.pause is None or on == self._paused:
            return
        self._paused = on
        if on:
            self.pause.pause()
            self._held_runs = list((runs or {}).values())
        else:
            self.pause.resume()
        for r in self._held_runs:
            (r.hold_time if on else r.release_time)(now)

    def _latency_cap(self, runs, t: float, known) -> float:
        """The furthest ahead (vehicle s) a state may be predicted: half the least time until a
        vehicle, flying on along its path at its ground speed (as it does until its swap), comes
        within MARGIN_KM of a known threat (exact in space and time: a moving threat's motion
        counted), at least MIN_LEAD_S; the other half is left to turn away.  A slow re-plan on a
        sped-up simulation must not plan from a point the vehicle reaches only after it met the
        threat; nor from one it passes before its new mission is active: that result comes back
        late and is re-planned from fresh states, a whole re-plan later, closer to the threat
        (three in a row took 295 s of a plane's time at 10x, when it was 296 s from the storm)."""
        need = math.inf
        for run in runs.values():
            if run.log.arrived:
                continue
            st = self._state(run, t, 0.0)
            path = np.concatenate([[st.position_km], np.asarray(self.plan.vehicle(run.sysid).path_km,
                                                                  float)[st.next_index:]])
            for th in known:
                hit = self.rp.path_intrusion(path, t, st.speed_m_s, th, MARGIN_KM)
                if hit is not None:
                    need = min(need, hit - t)
        return max(MIN_LEAD_S, need / 2.0)

    def _state(self, run, t: float, latency_s: float):
        """planner.replan.VehicleState of a run, predicted ``latency_s`` vehicle seconds ahead."""
        s = run.sysid
        vp = self.plan.vehicle(s)
        path = np.asarray(vp.path_km, float)
        _, lat, lon, alt, _ = run.log.samples[-1]
        x, y = latlon_e7_to_local(lat, lon, self.scenario.origin)
        pos = np.array([float(x), float(y), (alt - self.scenario.origin.alt_m) / 1000.0])
        g = run.last.get("GLOBAL_POSITION_INT")
        vx, vy = (g.vy / 100.0, g.vx / 100.0) if g is not None else (0.0, 0.0)  # east, north m/s
        speed = math.hypot(vx, vy)
        course = math.atan2(vy, vx) if speed > 1.0 else None
        if run.log.arrived:
            return self.rp.VehicleState(s, t + latency_s, *pos, course or 0.0, max(speed, vp.speed_m_s), len(path))
        nxt = self.index_map[s].get(run.log.current_seq)
        if nxt is None:  # a DO item or the home: the next positional item's vertex
            later = [v for q, v in sorted(self.index_map[s].items()) if q > run.log.current_seq]
            nxt = later[0] if later else len(path) - 1
        v = speed if speed > 1.0 else vp.speed_m_s
        q, c, nxt = advance_along(pos, path, nxt, v * latency_s / 1000.0)
        heading = c if c is not None else (course or 0.0)
        return self.rp.VehicleState(s, t + latency_s, float(q[0]), float(q[1]), float(q[2]), heading, v, nxt)

    def _late(self, res, runs) -> list[int]:
        """Re-planned vehicles that already flew past the first leg of their new path."""
        late = []
        for s in list(res.replanned) + list(res.holds):
            p = np.asarray(res.plan.vehicle(s).path_km, float)
            if len(p) < 2:
                continue
            _, lat, lon, _, _ = runs[s].log.samples[-1]
            x, y = latlon_e7_to_local(lat, lon, self.scenario.origin)
            d = p[1, :2] - p[0, :2]
            L2 = float(d @ d)
            u = float((np.array([float(x), float(y)]) - p[0, :2]) @ d / L2) if L2 > 1e-12 else 0.0
            if u > 0.7:
                late.append(s)
        return late

    def _finish_job(self, ev: ReplanEvent, now: float, runs, dispatcher) -> None:
        job, self._job = self._job, None
        wall = time.monotonic() - job["wall0"]
        ev.replan_wall_s += wall
        try:
            res = job["future"].result()
        except Exception as e:  # noqa: BLE001  (reported as the event's failure, never lost)
            self._close(ev, now, f"re-plan at {ev.known_s:g} s failed: {e}; every vehicle keeps its mission")
            return
        ev.cpu_s += res.cpu_s
        late = self._late(res, runs)
        self.latency_wall_s = max(INITIAL_LATENCY_WALL_S, 1.5 * wall + self.swap_wall_s)
        if late and ev.attempts < REPLAN_ATTEMPTS:
            t = self.fleet_time(runs)
            if t is not None:
                self._start_job(ev, t, runs, now)
                return
        ev.t_s, ev.message, ev.success = job["t_s"], res.message, res.success
        ev.replanned, ev.holds = list(res.replanned), dict(res.holds)
        ev.arrival_spread_s = res.arrival_spread_s
        records, todo = self._resume_missions(ev, res)
        if not todo:
            self._adopt_plan(ev, res, runs, records, now)
            return
        batch = self.swap(dispatcher, todo, {s: self.missions[s] for s in todo},
                          {s: self._safe_point(res, s) for s in todo})
        for s in todo:
            runs[s].begin_swap()
        self._swapping = {"batch": batch, "ev": ev, "res": res, "todo": todo, "records": records,
                          "wall0": time.monotonic()}

    def _resume_missions(self, ev: ReplanEvent, res) -> tuple[list[SwapRecord], dict]:
        """Every re-planned vehicle's resume mission ({sysid: (mission, resume seq)}), and a
        failed record for each that has none."""
        out, todo = [], {}
        for s in sorted(set(res.replanned) | set(res.holds)):
            vp = res.plan.vehicle(s)
            ev.old_paths[s] = np.asarray(self.plan.vehicle(s).path_km, float)
            ev.new_paths[s] = np.asarray(vp.path_km, float)
            try:
                todo[s] = resume_mission(self.missions[s], vp, self.first.vehicle(s), self.scenario.vehicle(s),
                                         self.scenario, hold=res.holds.get(s))
            except ValueError as e:
                out.append(SwapRecord(s, False, None, 0.0, f"UAV {s}: no resume mission ({e}); it keeps its old mission"))
        return out, todo

    def _swaps_done(self, now: float, runs) -> None:
        """Every swap of the batch ended: the swapped vehicles take their new missions."""
        sw, self._swapping = self._swapping, None
        wall = time.monotonic() - sw["wall0"]
        self.swap_wall_s = wall
        ev, res, reports = sw["ev"], sw["res"], sw["batch"].reports
        records = sw["records"]
        for s, (mission, resume) in sw["todo"].items():
            runs[s].end_swap()
            records.append(self._adopted(ev, res, s, runs[s], mission, resume, reports[s], wall))
        self._adopt_plan(ev, res, runs, records, now)

    def _adopt_plan(self, ev: ReplanEvent, res, runs, records: list[SwapRecord], now: float) -> None:
        ev.swaps += records
        self.plan = res.plan
        self.arrival_abs.update({s: t for s, t in res.arrival_abs_s.items() if math.isfinite(t)})
        self._retime_kept(res, runs, {w.sysid for w in ev.swaps})
        self._close(ev, now, None)

    def _retime_kept(self, res, runs, swapped: set) -> None:
        """The vehicles that keep their missions fly them to the arrival the re-plan timed them at
        (its separation check assumed it): their schedule keepers aim there from now on."""
        for s, r in runs.items():
            t = res.arrival_abs_s.get(s)
            k = r.schedule
            if s in swapped or k is None or t is None or not math.isfinite(t) or s in self.held:
                continue
            if abs(t - k.arrival_s) > 0.5:
                k.arrival_s, k.last_s = t, None

    def _safe_point(self, res, s: int) -> tuple[float, float, float]:
        """(lat deg, lon deg, m above home) to hold at if the swap and its restore fail: the hold
        centre, else where the new path starts (outside every threat, checked by the re-plan)."""
        h = res.holds.get(s)
        x, y, z = (h.x_km, h.y_km, h.z_km) if h else tuple(np.asarray(res.plan.vehicle(s).path_km, float)[0])
        lat, lon = local_to_latlon_e7(x, y, self.scenario.origin)
        return int(lat) / 1e7, int(lon) / 1e7, 1000.0 * (z - home_z_km(self.first.vehicle(s), self.scenario))

    def _adopted(self, ev, res, s, run, mission, resume, rep, wall) -> SwapRecord:
        hold = res.holds.get(s)
        vp = res.plan.vehicle(s)
        lg = run.log
        t_end = (lg.last_time_s - lg.start_s) if lg.last_time_s is not None else None
        _, lat, lon, alt, _ = lg.samples[-1]
        x, y = latlon_e7_to_local(lat, lon, self.scenario.origin)
        pos = (float(x), float(y), (alt - self.scenario.origin.alt_m) / 1000.0)
        secs = getattr(rep, "seconds", wall)
        if not rep.ok:
            return SwapRecord(s, False, t_end, secs, f"UAV {s}: swap failed: {rep.message}", hold is not None, pos)
        arrival = res.arrival_abs_s.get(s, math.nan)
        run.adopt(mission, resume, vp.speed_m_s, arrival if hold is None else None)
        self.missions[s] = mission
        self.index_map[s] = nav_vertex_index(mission, vp.path_km, self.scenario)
        self.start_s[s] = res.start_s.get(s, ev.t_s)
        if hold is not None:
            self.held[s] = hold
        what = f"holding at ({hold.x_km:.2f}, {hold.y_km:.2f}) km: {hold.reason}" if hold else "new path"
        return SwapRecord(s, True, t_end, secs, f"UAV {s}: {what}; new mission active from item {resume}",
                          hold is not None, pos)

    def _close(self, ev: ReplanEvent, now: float, error: str | None) -> None:
        self._hold(False, now)  # the re-plan and its swaps are over: the vehicles' time runs again
        if error:
            ev.message = error
        ok_t = [w.t_s for w in ev.swaps if w.ok and w.t_s is not None]
        if ev.swaps and len(ok_t) == len(ev.swaps):
            ev.reaction_s = max(ok_t) - ev.known_s
            ev.reaction_wall_s = time.monotonic() - self._known_wall
        elif not ev.swaps and not error:
            ev.reaction_s, ev.reaction_wall_s = 0.0, 0.0  # nothing touched: nothing to swap
        self.messages += [w.message for w in ev.swaps if not w.ok]
        if error:
            self.messages.append(error)
        self._event_i += 1
        self._known_wall = None
