"""The facade: ``plan(scenario)`` runs ACO, MMACO or MMACO-DE and returns a checked PlanResult.

Steps 1-12 of the paper: one colony per UAV (or several sub-colonies per UAV so that DE has at
least three pheromone matrices), ants walk to the targets, routes are evaluated, DE mutates and
crosses the colonies' pheromone matrices, the ants walk again on the trial matrices, greedy
selection keeps the better matrix, the best ant updates it, repeat for Nc_max iterations.  Then
every vehicle's best route is smoothed into a flyable path, speeds are set so that arrivals
coincide, separation d_ss(t) is checked in time, conflicts are re-planned, and the result is
verified constraint by constraint.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from . import colony as col
from .cooperation import arc_lengths_km, positions_at, required_separation_km
from .lattice import Lattice, build_lattice
from .postprocess import Ends, altitude_offset, check_path, path_length_km, smooth_route, vehicle_ends, vehicle_space
from .result import PlanResult, VehiclePlan
from .scenario import Scenario
from .validity import Space

N_FRACTIONS = 48  # samples along a route for the cooperation penalty
SEPARATION_DT_S = 0.25  # time step of the separation check (0.25 s is < 10 m at 40 m/s)
SEPARATION_TOL_KM = 1e-6  # 1 mm of floating-point slack (goals may sit exactly d apart)


@dataclass
class _Colony:
    vehicle: int  # index into scenario.vehicles
    start: int
    goal: int
    ants: int
    best_route: np.ndarray | None = None
    best_len: float = math.inf
    best_cost: float = math.inf


def plan(scenario: Scenario, *, rng=None, callback=None) -> PlanResult:
    """Plan cooperative paths for every vehicle of ``scenario``.

    ``rng``: None (use ``scenario.algorithm.seed``), an int seed, or a ``numpy.random.Generator``;
    the same seed gives the same plan.  ``callback(iteration, best_costs_km)`` is called after every
    iteration (``best_costs_km`` {sysid: best route cost so far}); return True to stop early.
    A plan that cannot meet the constraints is returned with ``success = False`` and a reason.
    """
    t0 = time.perf_counter()
    algo = scenario.algorithm
    seed_used = algo.seed if rng is None else (rng if isinstance(rng, (int, np.integer)) else None)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(algo.seed if rng is None else rng)
    walk_rng, de_rng = (np.random.default_rng(s) for s in gen.bit_generator.seed_seq.spawn(2)) if hasattr(
        gen.bit_generator, "seed_seq"
    ) else (gen, gen)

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
            return _failure(scenario, t0, seed_used, f"UAV {v.sysid}: its {which} cannot be connected to the free airspace "
                            f"(lattice grid_km {algo.grid_km}, grid_z_km {algo.grid_z_km})")
        attach.append((s, g))

    cpv = algo.colonies_per_vehicle or (math.ceil(3 / V) if algo.name == "mmaco-de" else 1)
    if algo.name == "mmaco-de" and V * cpv < 3:
        cpv = math.ceil(3 / V)
    ants_per = max(1, math.ceil(algo.ants / cpv))
    colonies = [_Colony(k, attach[k][0], attach[k][1], ants_per) for k in range(V) for _ in range(cpv)]
    C = len(colonies)
    tau = np.full((C, lat.n, lat.nbr.shape[1]), algo.tau_max, dtype=float)
    goals = np.array([lat.pos[c.goal] for c in colonies])
    eta = np.stack([col.heuristic(lat.pos, g) for g in goals])
    dgoal = np.stack([np.linalg.norm(lat.pos - g, axis=1) for g in goals])
    const_km = np.array([
        np.linalg.norm(ends[c.vehicle].top - ends[c.vehicle].start)
        + np.linalg.norm(lat.pos[c.start] - ends[c.vehicle].top)
        + np.linalg.norm(lat.pos[c.goal] - ends[c.vehicle].approach)
        + np.linalg.norm(ends[c.vehicle].goal - ends[c.vehicle].approach)
        for c in colonies
    ])
    history = {v.sysid: [] for v in scenario.vehicles}
    ctx = _Ctx(scenario, lat, colonies, tau, eta, dgoal, const_km, walk_rng, de_rng, history)

    # ---------------------------------------------------------------- steps 1-12
    nit = ctx.iterate(list(range(C)), algo.iterations, obstacles=None, weight=algo.separation_weight, callback=callback)
    if any(c.best_route is None for c in colonies):
        bad = sorted({scenario.vehicles[c.vehicle].sysid for c in colonies if c.best_route is None})
        if all(ctx.vehicle_best(k) is None for k in range(V) if scenario.vehicles[k].sysid in bad):
            return _failure(scenario, t0, seed_used, f"UAV {bad[0]}: no ant reached the goal: no free route "
                            "between start and goal (terrain, ceiling or no-fly zones block it)", history, nit)

    # ---------------------------------------------------------------- paths, timing, conflicts
    paths, reasons = [], []
    for k in range(V):  # vehicles in priority order: each keeps clear of those before it
        p, why = _path_for(ctx, space, ends, k, others=paths)
        paths.append(p)
        reasons.append(why)
    weight = algo.separation_weight
    repairs = 0
    while repairs < algo.max_repairs:
        speeds, arrivals, spread = equal_arrival_speeds(scenario, paths)
        conflict = separation_conflict(scenario, paths, speeds) if V > 1 else None
        broken = [k for k in range(V) if reasons[k] or check_path(space, scenario, ends[k], paths[k])]
        if conflict is None and not broken:
            break
        repairs += 1
        if not broken and _try_resolve(space, scenario, ends, paths, conflict):
            continue
        if broken:
            k = broken[-1]  # a path that breaks a flight limit: walk again for that vehicle
        else:
            weight *= 4.0
            # the later vehicle gives way first; if that was not enough, the earlier one tries
            k = max(conflict[0], conflict[1]) if repairs % 2 == 1 else min(conflict[0], conflict[1])
        others = {j: (paths[j], None) for j in range(V) if j != k}
        ids = [i for i, c in enumerate(colonies) if c.vehicle == k]
        keep = [(c.best_cost, c.best_route, c.best_len) for c in (colonies[i] for i in ids)]
        for i in ids:  # the re-plan judges routes against the others' final paths
            colonies[i].best_cost = math.inf
            colonies[i].best_route = None
            colonies[i].best_len = math.inf
        nit += ctx.iterate(ids, algo.iterations, obstacles=others if V > 1 else {}, weight=weight, callback=None)
        if ctx.vehicle_best(k) is None:
            for i, kp in zip(ids, keep):
                colonies[i].best_cost, colonies[i].best_route, colonies[i].best_len = kp
            continue
        paths[k], reasons[k] = _path_for(ctx, space, ends, k, others=[paths[j] for j in range(V) if j != k])

    speeds, arrivals, spread = equal_arrival_speeds(scenario, paths)
    min_sep, margin, conflict = separation_summary(scenario, paths, speeds)

    violations = []
    for k, v in enumerate(scenario.vehicles):
        if reasons[k]:
            violations.append(f"UAV {v.sysid}: {reasons[k]}")
        for why in check_path(space, scenario, ends[k], paths[k]):
            violations.append(f"UAV {v.sysid}: {why}")
        if not (v.min_speed_m_s - 1e-9 <= speeds[k] <= v.max_speed_m_s + 1e-9):
            violations.append(f"UAV {v.sysid}: speed {speeds[k]:.2f} m/s outside [{v.min_speed_m_s}, {v.max_speed_m_s}]")
    if conflict is not None:
        a, b, t, d, need = conflict
        violations.append(
            f"UAV {scenario.vehicles[a].sysid} and UAV {scenario.vehicles[b].sysid} are {1000 * d:.1f} m apart at "
            f"t = {t:.1f} s; d_ss requires {1000 * need:.1f} m (after {repairs} re-plans)"
        )

    vplans = []
    for k, v in enumerate(scenario.vehicles):
        L = path_length_km(paths[k])
        straight = float(np.linalg.norm(np.subtract(v.goal_km, v.start_km)))
        vplans.append(VehiclePlan(v.sysid, paths[k], L, straight, float(speeds[k]), float(arrivals[k]),
                                  ctx.vehicle_cost(k)))
    best = min(vplans, key=lambda p: p.efficiency).sysid
    success = not violations
    if success:
        msg = f"planned {V} UAV{'s' if V > 1 else ''} with {algo.name}"
        if spread > 1e-6:
            msg += f"; arrival spread {spread:.1f} s (speed limits do not allow equal arrival)"
        if repairs:
            msg += f"; {repairs} re-plan{'s' if repairs > 1 else ''} to resolve conflicts"
    else:
        msg = violations[0] + (f" (+{len(violations) - 1} more)" if len(violations) > 1 else "")
    return PlanResult(
        scenario=scenario.name, algorithm=algo.name, success=success, message=msg, vehicles=tuple(vplans),
        best_sysid=best, min_separation_km=min_sep, min_separation_margin_km=margin, arrival_spread_s=spread,
        history=history, nit=nit, seconds=time.perf_counter() - t0, seed=seed_used, violations=tuple(violations),
    )


# ------------------------------------------------------------------------------------------------


class _Ctx:
    """The running colonies: pheromone, best routes, generators; ``iterate`` is steps 4-11."""

    def __init__(self, scenario, lat: Lattice, colonies, tau, eta, dgoal, const_km, walk_rng, de_rng, history):
        self.sc = scenario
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
        self.goal_nodes = np.array([c.goal for c in colonies])

    def vehicle_best(self, k):
        cs = [c for c in self.colonies if c.vehicle == k and c.best_route is not None]
        return min(cs, key=lambda c: c.best_cost) if cs else None

    def vehicle_cost(self, k) -> float:
        b = self.vehicle_best(k)
        return b.best_cost if b else math.inf

    def _walk(self, ids, taus):
        ant_col = np.concatenate([np.full(self.colonies[i].ants, j) for j, i in enumerate(ids)])
        w = col.walk(self.lat.nbr, taus, self.eta[ids], self.dgoal[ids], ant_col, self.starts[ids],
                     self.goal_nodes[ids], self.algo.alpha, self.algo.beta, self.walk_rng)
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
            w1, ac1 = self._walk(ids, self.tau[ids])
            J1, L1 = self._costs(w1, ac1, ids, others, weight)
            if a.name == "mmaco-de":
                trials = np.empty_like(self.tau[ids])
                for j, i in enumerate(ids):
                    if len(self.colonies) >= 3:
                        mut, _ = col.de_mutation(self.tau, i, a.de_f, self.de_rng)
                    else:
                        mut = self.tau[i]
                    trials[j] = col.de_crossover(self.tau[i], mut, a.de_cr, a.tau_min, a.tau_max, self.de_rng)
                w2, ac2 = self._walk(ids, trials)
                J2, L2 = self._costs(w2, ac2, ids, others, weight)
            for j, i in enumerate(ids):
                c = self.colonies[i]
                mine = np.nonzero(ac1 == j)[0]
                b1 = mine[np.argmin(J1[mine])]
                sel_w, sel_b, sel_J, sel_L = w1, b1, J1[b1], L1[b1]
                if a.name == "mmaco-de":
                    mine2 = np.nonzero(ac2 == j)[0]
                    b2 = mine2[np.argmin(J2[mine2])]
                    if col.de_select(J1[b1], J2[b2]):  # eq. (16)
                        self.tau[i] = trials[j]
                        sel_w, sel_b, sel_J, sel_L = w2, b2, J2[b2], L2[b2]
                if a.name == "aco":
                    col.classical_update(self.tau[i], w1, mine, J1, a.rho, a.q)
                else:
                    col.maxmin_update(self.tau[i], sel_w, sel_b, sel_J, a.rho, a.q, a.tau_min, a.tau_max)
                if np.isfinite(sel_J) and sel_J < c.best_cost:
                    c.best_cost, c.best_len = float(sel_J), float(sel_L)
                    c.best_route = sel_w.route(sel_b).copy()
            best = {}
            for k, v in enumerate(self.sc.vehicles):
                if any(self.colonies[i].vehicle == k for i in ids):
                    best[v.sysid] = self.vehicle_cost(k)
                    self.history[v.sysid].append(best[v.sysid])
            if callback is not None and callback(it, best):
                return it + 1
        return iterations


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


def _path_for(ctx: _Ctx, space: Space, ends, k: int, others=()):
    """Vehicle k's flyable path from its best route.  With fixed paths of other UAVs, two candidates:
    smoothing that never worsens the separation, and free smoothing whose conflicts are then
    resolved locally (altitude offset, vertex pushes); the one without conflict, then the shorter, wins."""
    b = ctx.vehicle_best(k)
    route = ctx.lat.pos[b.best_route]
    if not len(others):
        return smooth_route(space, ctx.sc, ends[k], route)
    coop = shortfall_fn(ctx.sc, others)
    cands = [smooth_route(space, ctx.sc, ends[k], route, coop=coop)]
    free, why = smooth_route(space, ctx.sc, ends[k], route)
    if not why:
        if coop(free) > 0:
            free = _resolve_locally(space, ctx.sc, ends[k], free, coop)
        if free is not None:
            cands.append((free, ""))

    def rank(c):
        p, w = c
        return (bool(w) or bool(check_path(space, ctx.sc, ends[k], p)), coop(p) > 0, path_length_km(p))

    return min(cands, key=rank)


def _resolve_locally(space, scenario, e, path, sf):
    """Clear ``path`` of the separation shortfall ``sf`` by an altitude offset over the conflict
    window, else by vertex pushes; None if neither keeps every flight limit."""
    from .postprocess import assemble, limit_turns, push_apart, relax, split_long

    space = vehicle_space(space, e)
    lo, hi = sf.region(path)
    if lo <= hi:
        for dz in (0.15, -0.15, 0.3, -0.3, 0.5, -0.5, 0.7, 0.9):
            q = altitude_offset(space, scenario, e, path, lo, hi, dz)
            if q is not None and sf(q) <= 0:
                return q
    mid = path[(1 if e.takeoff else 0): len(path) - (1 if e.landing else 0)]

    def f(m):
        return sf(assemble(e, m))

    f.region = lambda m: sf.region(assemble(e, m))
    mid = relax(space, push_apart(space, mid, f, rounds=16), coop=f)
    mid, why = limit_turns(space, mid, scenario.constraints.max_turn_deg, coop=f, radius_km=e.turn_radius_km)
    q = split_long(assemble(e, mid), scenario.constraints.max_segment_km)
    if why or sf(q) > 0 or check_path(space, scenario, e, q):
        return None
    return q


def shortfall_fn(scenario: Scenario, others, n: int = 800):
    """``f(path) -> km^2``: integral over the path of max(0, d_ss - distance) to each fixed path.

    Positions are compared at equal fractions of flight time; with equal arrival times and
    constant speeds that is equal fractions of path length, so no speeds are needed."""
    c = scenario.constraints
    # include both sides of T_lm so the step of d_ss(t) is sampled exactly where it bites
    # denser near the end too: the UAVs converge on their goals there
    f = np.unique(np.concatenate([np.linspace(0.0, 1.0, n), np.linspace(0.97, 1.0, n // 8),
                                  np.linspace(0.995, 1.0, 50), [c.final_phase_fraction]]))
    need = np.where(f <= c.final_phase_fraction + 1e-9, c.safe_distance_km, c.final_safe_distance_km)
    wgt = np.gradient(f)  # quadrature weights for the uneven samples
    fixed = [_at_fractions(np.asarray(p, float), f) for p in others]

    def per_sample(path):
        q = _at_fractions(path, f)
        return sum(np.maximum(0.0, need - np.linalg.norm(q - o, axis=1)) for o in fixed)

    def shortfall(path):
        ps = per_sample(path)
        return float((np.where(ps > SEPARATION_TOL_KM, ps, 0.0) * wgt).sum() * path_length_km(path))

    def region(path):
        """(first, last) fraction of flight where the separation falls short."""
        bad = np.nonzero(per_sample(path) > SEPARATION_TOL_KM)[0]
        return (float(f[bad[0]]), float(f[bad[-1]])) if len(bad) else (1.0, 0.0)

    shortfall.region = region
    return shortfall


def _at_fractions(path, f):
    s = arc_lengths_km(path)
    return np.stack([np.interp(f * s[-1], s, path[:, d]) for d in range(3)], axis=-1)


def _try_resolve(space, scenario, ends, paths, conflict) -> bool:
    """Resolve a conflict without a new search: climb/descend or push one of the two UAVs (the
    later first) until it is clear of everyone (eq. 1 is a 3D distance).  True if a path changed."""
    a, b = conflict[0], conflict[1]
    for k in (max(a, b), min(a, b)):
        sf = shortfall_fn(scenario, [paths[j] for j in range(len(paths)) if j != k])
        path = paths[k]
        if sf.region(path)[0] > sf.region(path)[1]:
            # the breach falls between samples: widen the samples' view with the check's time
            continue
        q = _resolve_locally(space, scenario, ends[k], path, sf)
        if q is None:
            continue
        trial = list(paths)
        trial[k] = q
        speeds, _, _ = equal_arrival_speeds(scenario, trial)
        c = separation_conflict(scenario, trial, speeds)
        if c is None or k not in c[:2]:  # k now clear of everyone; other pairs are next
            paths[k] = q
            return True
    return False


def equal_arrival_speeds(scenario: Scenario, paths) -> tuple[np.ndarray, np.ndarray, float]:
    """Speeds (m/s) within each vehicle's limits that make the arrival times equal (eqs. 3-5).

    The common flight time T minimises sum_k (v_k / cruise_k - 1)^2 over the times every vehicle
    can meet, i.e. T = sum a_k^2 / sum a_k with a_k = L_k / cruise_k, clipped into
    [max_k L_k / vmax_k, min_k L_k / vmin_k].  When that interval is empty the arrival spread is
    minimised instead (T in the gap, speeds clipped) and returned.  Returns (speeds, arrivals, spread).
    """
    L = np.array([path_length_km(p) * 1000.0 for p in paths])  # m
    vs = scenario.vehicles
    cruise = np.array([v.cruise_speed_m_s for v in vs])
    vmin = np.array([v.min_speed_m_s for v in vs])
    vmax = np.array([v.max_speed_m_s for v in vs])
    lo, hi = float(np.max(L / vmax)), float(np.min(L / vmin))
    a = L / cruise
    T = float((a**2).sum() / a.sum())
    T = min(max(T, lo), hi) if lo <= hi else 0.5 * (lo + hi)
    v = np.clip(L / T, vmin, vmax)
    arr = L / v
    return v, arr, float(arr.max() - arr.min())


def _separations(scenario: Scenario, paths, speeds):
    arr = [path_length_km(p) * 1000.0 / s for p, s in zip(paths, speeds)]
    horizon = max(arr)
    t = np.arange(0.0, horizon + SEPARATION_DT_S, SEPARATION_DT_S)
    pos = [positions_at(p, s, t) for p, s in zip(paths, speeds)]
    c = scenario.constraints
    need = required_separation_km(t, horizon, c.safe_distance_km, c.final_safe_distance_km, c.final_phase_fraction)
    out = []
    for a in range(len(paths)):
        for b in range(a + 1, len(paths)):
            d = np.linalg.norm(pos[a] - pos[b], axis=1)
            out.append((a, b, t, d, need))
    return out


def separation_conflict(scenario: Scenario, paths, speeds):
    """The worst breach of d_ss(t) (eqs. 1-2) as (a, b, t_s, dist_km, need_km), or None."""
    worst = None
    for a, b, t, d, need in _separations(scenario, paths, speeds):
        short = need - d
        i = int(np.argmax(short))
        if short[i] > SEPARATION_TOL_KM and (worst is None or short[i] > worst[4] - worst[3]):
            worst = (a, b, float(t[i]), float(d[i]), float(need[i]))
    return worst


def separation_summary(scenario: Scenario, paths, speeds):
    """(min distance km over all pairs and times, min of distance - d_ss(t) km, worst conflict)."""
    if len(paths) < 2:
        return math.inf, math.inf, None
    seps = _separations(scenario, paths, speeds)
    dmin = min(float(d.min()) for _, _, _, d, _ in seps)
    margin = min(float((d - need).min()) for _, _, _, d, need in seps)
    return dmin, margin, separation_conflict(scenario, paths, speeds)


def _failure(scenario, t0, seed, msg, history=None, nit=0) -> PlanResult:
    return PlanResult(
        scenario=scenario.name, algorithm=scenario.algorithm.name, success=False, message=msg, vehicles=(),
        best_sysid=None, min_separation_km=math.inf, min_separation_margin_km=math.inf, arrival_spread_s=math.inf,
        history=history or {v.sysid: [] for v in scenario.vehicles}, nit=nit, seconds=time.perf_counter() - t0,
        seed=seed, violations=(msg,),
    )
