"""The facade: ``plan(scenario)`` runs ACO, MMACO or MMACO-DE and returns a checked PlanResult.

``plan`` runs five stages, each a function below: set-up (lattice, attach points, colonies,
heuristic), search (steps 1-12 of the paper: ants walk, DE mutates / crosses / selects the
colonies' pheromone, the best ant updates it, for Nc_max iterations), flyable paths (smoothing,
turn and segment limits, each vehicle's shortest), conflict resolution (separation d_ss(t) checked
in continuous time; resolved first in time: a common arrival and start delays, vehicles placed in
order against space-time reservations; then altitude offsets and local repairs, else re-plans) and
the final check, constraint by constraint.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from . import colony as col
from . import pheromone as ph
from .conflicts import (Timing, closest_spread, equal_arrival_speeds, path_for, schedule, separation_conflict,
                        separation_summary, shortfall_fn, try_resolve)
from .cooperation import arc_lengths_km
from .frames import terrain_frame_split
from .lattice import Lattice, build_lattice
from .postprocess import check_path, path_length_km, vehicle_ends, vehicle_space
from .result import PlanResult, VehiclePlan
from .scenario import Scenario
from .validity import Space

__all__ = ["plan", "equal_arrival_speeds", "separation_conflict", "separation_summary", "shortfall_fn"]

N_FRACTIONS = 48  # samples along a route for the cooperation penalty


@dataclass
class _Colony:
    vehicle: int  # index into scenario.vehicles
    start: int
    goal: int
    ants: int
    best_route: np.ndarray | None = None
    best_len: float = math.inf
    best_cost: float = math.inf


class _Failed(Exception):
    """A stage found that no plan can be made; the message says why (one line)."""


def plan(scenario: Scenario, *, rng=None, callback=None) -> PlanResult:
    """Plan cooperative paths for every vehicle of ``scenario``.

    ``rng``: None (use ``scenario.algorithm.seed``), an int seed, or a ``numpy.random.Generator``;
    the same seed gives the same plan.  ``callback(iteration, best_costs_km)`` is called after every
    iteration (``best_costs_km`` {sysid: best route cost so far}); return True to stop early.
    A plan that cannot meet the constraints is returned with ``success = False`` and a reason.
    """
    t0 = time.perf_counter()
    seed_used = scenario.algorithm.seed if rng is None else (rng if isinstance(rng, (int, np.integer)) else None)
    ctx = None
    try:
        ctx = _set_up(scenario, rng)
        _search(ctx, callback)
        paths, reasons = _flyable_paths(ctx)
        repairs = _resolve_conflicts(ctx, paths, reasons)
    except _Failed as e:
        return _failure(scenario, t0, seed_used, str(e), ctx)
    return _final_check(ctx, paths, reasons, repairs, t0, seed_used)


# ---------------------------------------------------------------- stage 1: set-up


def _set_up(scenario: Scenario, rng) -> "_Ctx":
    """Lattice, attach nodes, colonies, pheromone at tau_max and the heuristic of every colony."""
    algo = scenario.algorithm
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(algo.seed if rng is None else rng)
    walk_rng, de_rng = (np.random.default_rng(s) for s in gen.bit_generator.seed_seq.spawn(2)) if hasattr(
        gen.bit_generator, "seed_seq"
    ) else (gen, gen)
    # a third stream for the corridor pool (planner.corridors): the search's draws stay as they were
    pool_rng = np.random.default_rng(gen.bit_generator.seed_seq.spawn(1)[0]) if hasattr(
        gen.bit_generator, "seed_seq") else gen
    space = Space(scenario)
    V = len(scenario.vehicles)
    ends = [vehicle_ends(space, v) for v in scenario.vehicles]
    lat = build_lattice(space, algo.grid_km, algo.grid_z_km, max_slope=min(e.min_slope for e in ends))
    attach = []
    for v, e in zip(scenario.vehicles, ends):
        s = _attach(vehicle_space(space, e), lat, e.top, outgoing=True)
        g = _attach(vehicle_space(space, e), lat, e.approach, outgoing=False)
        if s is None or g is None:
            which = "start" if s is None else "goal"
            raise _Failed(f"UAV {v.sysid}: its {which} cannot be connected to the free airspace "
                          f"(lattice grid_km {algo.grid_km}, grid_z_km {algo.grid_z_km})")
        attach.append((s, g))
    cpv = algo.colonies_per_vehicle or (math.ceil(3 / V) if algo.name == "mmaco-de" else 1)
    if algo.name == "mmaco-de" and V * cpv < 3:
        cpv = math.ceil(3 / V)
    ants_per = max(1, math.ceil(algo.ants / cpv))
    colonies = [_Colony(k, attach[k][0], attach[k][1], ants_per) for k in range(V) for _ in range(cpv)]
    shape = (len(colonies), lat.n, lat.nbr.shape[1])
    if algo.tau_init == "random":  # [choice] colonies that differ from the start, so DE has something to combine
        tau = de_rng.uniform(algo.tau_min, algo.tau_max, size=shape)
    else:
        tau = np.full(shape, algo.tau_max, dtype=float)
    eta, dgoal = _heuristics(lat, colonies, algo)
    for c in colonies:
        if not np.isfinite(dgoal[colonies.index(c), c.start]):
            raise _Failed(f"UAV {scenario.vehicles[c.vehicle].sysid}: no free route between start and goal on the "
                          f"lattice (terrain, ceiling or no-fly zones block it at grid_km {algo.grid_km})")
    const_km = np.array([
        np.linalg.norm(ends[c.vehicle].top - ends[c.vehicle].start)
        + np.linalg.norm(lat.pos[c.start] - ends[c.vehicle].top)
        + np.linalg.norm(lat.pos[c.goal] - ends[c.vehicle].approach)
        + np.linalg.norm(ends[c.vehicle].goal - ends[c.vehicle].approach)
        for c in colonies
    ])
    history = {v.sysid: [] for v in scenario.vehicles}
    ctx = _Ctx(scenario, space, ends, lat, colonies, tau, eta, dgoal, const_km, walk_rng, de_rng, history)
    ctx.pool_rng = pool_rng
    return ctx


# ---------------------------------------------------------------- stage 2: search


def _search(ctx: "_Ctx", callback) -> None:
    """Steps 1-12 for every colony at once; fails if a vehicle has no route at all."""
    a = ctx.algo
    # [choice] each vehicle's own shortest route first: separation is resolved in time afterwards
    # (stage 4), so the cooperation penalty only steers the re-plans
    ctx.iterate(list(range(len(ctx.colonies))), a.iterations, obstacles={}, weight=0.0, callback=callback)
    k = unrouted_vehicle(ctx)
    if k is not None:
        raise _Failed(f"UAV {ctx.sc.vehicles[k].sysid}: no ant reached the goal: no free route between start and "
                      "goal (terrain, ceiling or no-fly zones block it)")


def unrouted_vehicle(ctx) -> int | None:
    """The first vehicle none of whose colonies found a route (a vehicle with at least one routed
    colony has a route), or None."""
    for k in range(len(ctx.sc.vehicles)):
        if ctx.vehicle_best(k) is None:
            return k
    return None


# ---------------------------------------------------------------- stage 3: flyable paths


def _flyable_paths(ctx: "_Ctx"):
    """Each vehicle's smoothed path on its own (separation is stage 4's); returns (paths, reasons)
    with reason "" where the path keeps every flight limit."""
    paths, reasons = [], []
    ctx.plain_paths = {}  # vehicle -> (path, why) from its colonies' routes where the pool's corridor won
    for k in range(len(ctx.sc.vehicles)):
        p, why = path_for(ctx, ctx.space, ctx.ends, k, others=())
        paths.append(p)
        reasons.append(why)
    return paths, reasons


POOL_REPAIRS = 2  # re-plans spent on the pool's corridors' conflicts before their reserve paths take over


# ---------------------------------------------------------------- stage 4: conflict resolution


def _resolve_conflicts(ctx: "_Ctx", paths, reasons) -> int:
    """Until no conflict and no broken path is left (at most ``max_repairs`` rounds): schedule in
    time (:func:`planner.conflicts.schedule`), then resolve a conflict left locally (altitude
    offset, vertex pushes), else walk again for the vehicle concerned.  ``paths`` / ``reasons``
    change in place; returns the number of rounds used."""
    sc, V = ctx.sc, len(ctx.sc.vehicles)
    weight = ctx.algo.separation_weight
    repairs = 0
    reserve = dict(ctx.plain_paths)
    first = list(paths), list(reasons)  # stage 3's paths: the fallback starts again from them
    while repairs < ctx.algo.max_repairs:
        tm = schedule(sc, paths, ctx.holds)
        conflict = tm.conflict
        broken = [k for k in range(V) if reasons[k] or check_path(ctx.space, sc, ctx.ends[k], paths[k])]
        if conflict is None and not broken:
            break
        if reserve and repairs >= POOL_REPAIRS:
            # [choice] a shorter corridor from the pool (planner.corridors) that meets the others where
            # re-plans cannot part them costs more than it saves: back to the colonies' own paths
            paths[:], reasons[:] = first  # the re-plans' detours around those corridors go too
            for k, (p, why) in reserve.items():
                paths[k], reasons[k] = p, why
            reserve = {}
            continue
        repairs += 1
        if not broken and try_resolve(ctx.space, sc, ctx.ends, paths, conflict, tm):
            continue
        if broken:
            k = broken[-1]  # a path that breaks a flight limit: walk again for that vehicle
        else:
            weight *= 4.0
            # the later vehicle gives way first; if that was not enough, the earlier one tries
            k = max(conflict[0], conflict[1]) if repairs % 2 == 1 else min(conflict[0], conflict[1])
        _replan(ctx, k, paths, reasons, weight)
    return repairs


def _replan(ctx: "_Ctx", k: int, paths, reasons, weight: float) -> None:
    """Walk again for vehicle k against the others' final paths; keep its old route if none is found."""
    V = len(ctx.sc.vehicles)
    others = {j: (paths[j], None) for j in range(V) if j != k}
    ids = [i for i, c in enumerate(ctx.colonies) if c.vehicle == k]
    keep = [(c.best_cost, c.best_route, c.best_len) for c in (ctx.colonies[i] for i in ids)]
    for i in ids:  # the re-plan judges routes against the others' final paths
        ctx.colonies[i].best_cost, ctx.colonies[i].best_route, ctx.colonies[i].best_len = math.inf, None, math.inf
    ctx.iterate(ids, ctx.algo.iterations, obstacles=others if V > 1 else {}, weight=weight, callback=None)
    if ctx.vehicle_best(k) is None:
        for i, kp in zip(ids, keep):
            ctx.colonies[i].best_cost, ctx.colonies[i].best_route, ctx.colonies[i].best_len = kp
        return
    paths[k], reasons[k] = path_for(ctx, ctx.space, ctx.ends, k, others=[paths[j] for j in range(V) if j != k])


# ---------------------------------------------------------------- stage 5: final check


def _final_check(ctx: "_Ctx", paths, reasons, repairs: int, t0: float, seed_used) -> PlanResult:
    """Every constraint of the final plan, re-checked; success only when none is broken."""
    sc, algo, V = ctx.sc, ctx.algo, len(ctx.sc.vehicles)
    if sc.mission.frame == "terrain":  # collinear vertices where terrain following would stray
        for k, e in enumerate(ctx.ends):
            paths[k] = terrain_frame_split(ctx.space, paths[k], 1 if e.takeoff else 0,
                                           len(paths[k]) - (2 if e.landing else 1), 3 * e.turn_radius_km)
    tm = schedule(sc, paths, ctx.holds)
    speeds, arrivals, spread = tm.speeds, tm.arrivals, tm.spread
    min_sep, margin, conflict = separation_summary(sc, paths, speeds, tm.delays, tm.holds)
    violations = []
    for k, v in enumerate(sc.vehicles):
        if reasons[k]:
            violations.append(f"UAV {v.sysid}: {reasons[k]}")
        violations += [f"UAV {v.sysid}: {why}" for why in check_path(ctx.space, sc, ctx.ends[k], paths[k])]
        if not (v.min_speed_m_s - 1e-9 <= speeds[k] <= v.max_speed_m_s + 1e-9):
            violations.append(f"UAV {v.sysid}: speed {speeds[k]:.2f} m/s outside [{v.min_speed_m_s}, {v.max_speed_m_s}]")
    if conflict is not None:
        a, b, t, d, need = conflict
        why = (f"no cooperative plan with a common arrival: UAV {sc.vehicles[a].sysid} and UAV {sc.vehicles[b].sysid} "
               f"are {1000 * d:.1f} m apart at t = {t:.1f} s; d_ss requires {1000 * need:.1f} m (after {repairs} "
               "re-plans; the speed limits leave no start delay that keeps them apart)")
        alt = closest_spread(sc, paths, tm) if not violations else None
        if alt is not None:  # the failed plan carries the alternative's timing, so it can be inspected
            tm, speeds, arrivals, spread = alt, alt.speeds, alt.arrivals, alt.spread
            min_sep, margin, _ = separation_summary(sc, paths, speeds, tm.delays, tm.holds)
            waits = ", ".join(f"UAV {v.sysid} {tm.delays[k]:.0f} s" for k, v in enumerate(sc.vehicles))
            why += (f"; closest feasible alternative: arrivals spread over {alt.spread:.0f} s (start delays {waits}; "
                    "these paths with these delays keep d_ss)")
        else:
            why += "; no feasible alternative found by delaying starts either"
        violations.append(why)
    vplans = []
    for k, v in enumerate(sc.vehicles):
        straight = float(np.linalg.norm(np.subtract(v.goal_km, v.start_km)))
        vplans.append(VehiclePlan(v.sysid, paths[k], path_length_km(paths[k]), straight, float(speeds[k]),
                                  float(arrivals[k]), ctx.vehicle_cost(k), float(tm.delays[k]), int(tm.holds[k])))
    success = not violations
    if success:
        msg = f"planned {V} UAV{'s' if V > 1 else ''} with {algo.name}"
        if spread > 1e-6:
            msg += f"; arrival spread {spread:.1f} s (speed limits do not allow equal arrival)"
        waits = [f"UAV {v.sysid} {tm.delays[k]:.0f} s" for k, v in enumerate(sc.vehicles) if tm.delays[k] > 0.05]
        if waits:
            msg += f"; start delays {', '.join(waits)}"
        if repairs:
            msg += f"; {repairs} re-plan{'s' if repairs > 1 else ''} to resolve conflicts"
    else:
        msg = violations[0] + (f" (+{len(violations) - 1} more)" if len(violations) > 1 else "")
    return PlanResult(
        scenario=sc.name, algorithm=algo.name, success=success, message=msg, vehicles=tuple(vplans),
        best_sysid=min(vplans, key=lambda p: p.efficiency).sysid, min_separation_km=min_sep,
        min_separation_margin_km=margin, arrival_spread_s=spread, history=ctx.history, nit=ctx.nit,
        seconds=time.perf_counter() - t0, seed=seed_used, violations=tuple(violations), **ctx.de_figures(),
    )


# ------------------------------------------------------------------------------------------------


class _Ctx:
    """The running colonies: pheromone, best routes, generators; ``iterate`` is steps 4-11."""

    def __init__(self, scenario, space, ends, lat: Lattice, colonies, tau, eta, dgoal, const_km, walk_rng, de_rng,
                 history):
        self.sc = scenario
        self.space = space
        self.ends = ends
        self.nit = 0
        self.evaluations = 0  # ant routes built and costed (walks on trial matrices included)
        self.de_changed = []  # per trial: fraction of pheromone entries the trial changes
        self.de_trials = 0
        self.de_accepted = 0
        self.algo = scenario.algorithm
        self.lat = lat
        self.colonies = colonies
        self.tau = tau
        self.eta = eta
        self.dgoal = dgoal
        self.const_km = const_km
        self.walk_rng = walk_rng
        self.de_rng = de_rng
        self.history = history
        self.starts = np.array([c.start for c in colonies])
        self.holds = tuple(1 if e.takeoff else 0 for e in ends)  # where a start delay is held
        self.goal_nodes = np.array([c.goal for c in colonies])
        self.plain_paths = {}  # vehicle -> (path, why) in reserve where the pool's corridor won (stage 3)
        self.active = ph.ActiveEntries(tau.shape, uniform=scenario.algorithm.tau_init != "random", nbr=lat.nbr)

    def de_figures(self) -> dict:
        """DE's effect: mean fraction of entries a trial matrix changes, share of trials kept, ant evaluations."""
        return dict(de_changed_fraction=float(np.mean(self.de_changed)) if self.de_changed else math.nan,
                    de_acceptance=self.de_accepted / self.de_trials if self.de_trials else math.nan,
                    ant_evaluations=self.evaluations)

    def vehicle_best(self, k):
        cs = [c for c in self.colonies if c.vehicle == k and c.best_route is not None]
        return min(cs, key=lambda c: c.best_cost) if cs else None

    def vehicle_cost(self, k) -> float:
        b = self.vehicle_best(k)
        return b.best_cost if b else math.inf

    def _walk(self, ids, taus):
        ant_col = np.concatenate([np.full(self.colonies[i].ants, j) for j, i in enumerate(ids)])
        every = ids == list(range(len(self.colonies)))  # no copy of the heuristics when all walk
        w = col.walk(self.lat.nbr, taus, self.eta if every else self.eta[ids], self.dgoal if every else self.dgoal[ids],
                     ant_col, self.starts[ids],
                     self.goal_nodes[ids], self.algo.alpha, self.algo.beta, self.walk_rng)
        self.evaluations += len(ant_col)
        return w, ant_col

    def _costs(self, w, ant_col, ids, obstacles, weight):
        """Route cost J_l (km): length start to goal, plus ``weight`` times the integral over the
        route of the separation shortfall to the other vehicles (km x km), sampled in fraction of
        flight time (arrivals are equalised, so the fraction of length is the fraction of time)."""
        L = col.route_lengths(w, self.lat.edge_km) + self.const_km[ids][ant_col]
        if obstacles is None:
            obstacles = self._current_others()
        veh = np.array([self.colonies[ids[j]].vehicle for j in ant_col])
        if not obstacles or weight <= 0:
            return L, L
        f = (np.arange(N_FRACTIONS) + 0.5) / N_FRACTIONS
        P = _sample_routes(self.lat.pos, w, f)  # (A, F, 3)
        c = self.sc.constraints
        need = np.where(f <= c.final_phase_fraction, c.safe_distance_km, c.final_safe_distance_km)
        pen = np.zeros(len(L))
        for k, (path, _speed) in obstacles.items():
            s = arc_lengths_km(path)
            q = np.stack([np.interp(f * s[-1], s, path[:, d]) for d in range(3)], axis=-1)  # (F, 3)
            dist = np.linalg.norm(P - q[None], axis=2)
            short = np.maximum(0.0, need[None] - dist)
            mask = veh != k
            pen += np.where(mask, (short * (np.where(np.isfinite(L), L, 0.0)[:, None] / N_FRACTIONS)).sum(axis=1), 0.0)
        return L + weight * pen, L

    def _current_others(self):
        """Best routes so far of every vehicle, as polylines (km), for the cooperation penalty."""
        out = {}
        for k in range(len(self.sc.vehicles)):
            b = self.vehicle_best(k)
            if b is not None:
                out[k] = (self.lat.pos[b.best_route], None)
        return out

    def iterate(self, ids, iterations, obstacles, weight, callback) -> int:
        a = self.algo
        ids = list(ids)
        for it in range(iterations):
            others = obstacles if obstacles is not None else self._current_others()
            whole = ids == list(range(len(self.colonies)))  # no copy of the pheromone when all walk
            w1, ac1 = self._walk(ids, self.tau if whole else self.tau[ids])
            J1, L1 = self._costs(w1, ac1, ids, others, weight)
            if a.name == "mmaco-de":  # eqs. (14)-(15) on the entries where colonies can differ (planner.pheromone)
                act = self.active.index(whole)
                trials = [col.de_trial_values(self.tau, i, act, a.de_f, a.de_cr, a.tau_min, a.tau_max, self.de_rng,
                                              mutate=len(self.colonies) >= 3) for i in ids]
                self.de_changed += [ph.changed_fraction(self.tau, i, act, v) for i, v in zip(ids, trials)]
                with ph.trial_matrices(self.tau, ids, act, trials):
                    w2, ac2 = self._walk(ids, self.tau if whole else self.tau[ids])
                J2, L2 = self._costs(w2, ac2, ids, others, weight)
            for j, i in enumerate(ids):
                c = self.colonies[i]
                mine = np.nonzero(ac1 == j)[0]
                b1 = mine[np.argmin(J1[mine])]
                sel_w, sel_b, sel_J, sel_L = w1, b1, J1[b1], L1[b1]
                if a.name == "mmaco-de":
                    mine2 = np.nonzero(ac2 == j)[0]
                    b2 = mine2[np.argmin(J2[mine2])]
                    self.de_trials += 1
                    if col.de_select(J1[b1], J2[b2]):  # eq. (16)
                        self.de_accepted += 1
                        ph.put(self.tau, i, act, trials[j])
                        sel_w, sel_b, sel_J, sel_L = w2, b2, J2[b2], L2[b2]
                if a.name == "aco":
                    col.classical_update(self.tau[i], w1, mine, J1, a.rho, a.q)
                else:
                    ph.maxmin_update(self.tau, i, self.active, sel_w, sel_b, sel_J, a.rho, a.q, a.tau_min, a.tau_max,
                                     sparse=a.name == "mmaco-de")
                if np.isfinite(sel_J) and sel_J < c.best_cost:
                    c.best_cost, c.best_len = float(sel_J), float(sel_L)
                    c.best_route = sel_w.route(sel_b).copy()
            best = {}
            for k, v in enumerate(self.sc.vehicles):
                if any(self.colonies[i].vehicle == k for i in ids):
                    best[v.sysid] = self.vehicle_cost(k)
                    self.history[v.sysid].append(best[v.sysid])
            self.nit += 1
            if callback is not None and callback(it, best):
                return it + 1
        return iterations


def _heuristics(lat: Lattice, colonies, algo):
    """(eta, dgoal) per colony: eq. (8) 1/d(b, goal) and the straight distance (``heuristic =
    "distance"``), or the **[choice]** cost-to-go: eta per edge from the backward shortest lattice
    distance to the goal, which also drives the progress rule (``heuristic = "cost-to-go"``)."""
    goals = [c.goal for c in colonies]
    if algo.heuristic == "distance":
        eta = np.stack([col.heuristic(lat.pos, lat.pos[g]) for g in goals])
        dgoal = np.stack([np.linalg.norm(lat.pos - lat.pos[g], axis=1) for g in goals])
        return eta, dgoal
    distinct = sorted(set(goals))
    cache = {}
    for g, h in zip(distinct, col.cost_to_go(lat.nbr, lat.edge_km, distinct)):  # one graph for every goal
        cache[g] = (col.edge_heuristic(lat.nbr, lat.edge_km, h, algo.grid_km), h)
    return np.stack([cache[g][0] for g in goals]), np.stack([cache[g][1] for g in goals])


def _sample_routes(pos, w: col.Walks, f: np.ndarray) -> np.ndarray:
    """Positions (A, F, 3) at fractions ``f`` of each ant's lattice route length."""
    nodes = np.where(w.nodes >= 0, w.nodes, 0)
    P = pos[nodes]  # (A, S, 3)
    idx = np.arange(nodes.shape[1])[None, :]
    valid = idx <= w.steps[:, None]
    P = np.where(valid[..., None], P, P[np.arange(len(P)), w.steps][:, None, :])
    seg = np.linalg.norm(np.diff(P, axis=1), axis=2)
    cum = np.concatenate([np.zeros((len(P), 1)), np.cumsum(seg, axis=1)], axis=1)
    total = cum[:, -1:]
    s = f[None, :] * total  # (A, F)
    # one searchsorted over all rows: offset each row so the rows stay sorted end to end
    off = (np.arange(len(P)) * (float(total.max()) + 1.0))[:, None]
    flat = (cum + off).ravel()
    pos_idx = np.searchsorted(flat, (s + off).ravel(), side="right").reshape(s.shape)
    j = np.clip(pos_idx - np.arange(len(P))[:, None] * cum.shape[1] - 1, 0, cum.shape[1] - 2)
    r = np.arange(len(P))[:, None]
    c0 = cum[r, j]
    c1 = cum[r, j + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(c1 > c0, (s - c0) / (c1 - c0), 0.0)
    return P[r, j] + (P[r, j + 1] - P[r, j]) * t[..., None]


def _attach(space: Space, lat: Lattice, p, outgoing: bool):
    """The nearest lattice node joined to point p by a free straight leg (None if none is)."""
    cand = lat.nearest_free(p, k=64)
    if len(cand) == 0:
        return None
    P = np.repeat(np.asarray(p, float)[None], len(cand), 0)
    ok = space.segments_ok(P, lat.pos[cand]) if outgoing else space.segments_ok(lat.pos[cand], P)
    hit = np.nonzero(ok)[0]
    return int(cand[hit[0]]) if len(hit) else None


def _failure(scenario, t0, seed, msg, ctx=None) -> PlanResult:
    return PlanResult(
        scenario=scenario.name, algorithm=scenario.algorithm.name, success=False, message=msg, vehicles=(),
        best_sysid=None, min_separation_km=math.inf, min_separation_margin_km=math.inf, arrival_spread_s=math.inf,
        history=ctx.history if ctx else {v.sysid: [] for v in scenario.vehicles}, nit=ctx.nit if ctx else 0,
        seconds=time.perf_counter() - t0, seed=seed, violations=(msg,), **(ctx.de_figures() if ctx else {}),
    )
