"""Pull a free polyline taut against the limits it touches: an elastic band (lengths km).

[choice] Beside the paper: the smoothed lattice route keeps the lattice's corridor but not its
shortest line, it bends wherever the lattice bends (about 3 % on the hard set).  An elastic band
shortens it: legs are split (1 km, then 0.5 km), and in red-black sweeps every interior vertex
moves toward the midpoint of its neighbours; a move that leaves the free space is first pushed
back along the gradient of the space's margin (out of a cylinder, up off a flank, down from the
ceiling) and then tried at half the step (bisection) until both legs are free and the two legs
are shorter.  Vertices whose neighbours see each other are dropped at the end of each level.
Every accepted move keeps the legs free, so the result is free; the caller checks it again.
"""
from __future__ import annotations

import numpy as np

from ..problem.geometry import split_long

PAD_KM = 0.002  # 2 m inside the limits: more than the margin can dip between two samples 20 m apart
POLISH_STEP_KM = 0.02  # leg sampling while polishing (the final check samples every 10 m)
STOP_KM = 1e-4  # a sweep that shortens the path by under 10 cm ends the last level
MIN_STEP_KM = 1e-5  # a move under 1 cm is not tried
COARSE_STOP_KM = 1e-3  # earlier levels end under 1 m a sweep: the next level goes on tightening


def polish(space, pts: np.ndarray, levels=(1.0, 0.5), sweeps: int = 60, omega: float = 1.0,
           stop_km: float = STOP_KM) -> np.ndarray:
    """``pts`` (N, 3) km, ends fixed, pulled taut inside ``space`` (a VehicleSpace: legs also
    keep the climb / descent slopes).  ``omega``: each move's first try goes ``omega`` times the
    way to the neighbours' midpoint (over-relaxation: above 1 the band, which otherwise creeps
    like a diffusion, converges in far fewer sweeps).  The last level ends when a sweep gains under
    ``stop_km``, the others under ``COARSE_STOP_KM``.  Never longer than ``pts``."""
    p = np.asarray(pts, float)
    for n, seg in enumerate(levels):
        p = split_long(p, seg)
        p = _band(space, p, sweeps, stop_km if n == len(levels) - 1 else COARSE_STOP_KM, omega)
        p = drop_seen(space, p)
    return p


def _free(space, a, b):
    """Legs a[i] -> b[i] free with PAD_KM to spare (sampled every POLISH_STEP_KM) and no steeper
    than the vehicle's climb / descent slopes."""
    a, b = np.broadcast_arrays(np.atleast_2d(a), np.atleast_2d(b))
    return legs_free(space, a, b, POLISH_STEP_KM, PAD_KM)


def legs_free(space, a, b, step_km: float, pad_km: float) -> np.ndarray:
    """Legs a[i] -> b[i] (n x 3 km) with ``pad_km`` to spare, sampled every ``step_km``, and no
    steeper than the vehicle's climb / descent slopes where ``space`` has them."""
    base = space.space if hasattr(space, "space") else space
    ok = base.segments_margin(a, b, step_km, refine=False) >= pad_km
    if hasattr(space, "max_slope"):
        d = b - a
        h = np.hypot(d[:, 0], d[:, 1])
        lim = np.where(d[:, 2] < 0, space.max_descent_slope, space.max_slope)
        ok &= np.abs(d[:, 2]) <= lim * h + 1e-9
    return ok


def _push_out(space, q, rounds: int = 3):
    """Points q (n, 3) moved along the margin's numerical gradient until each is PAD_KM inside."""
    e = 1e-4
    base = space.space if hasattr(space, "space") else space
    for _ in range(rounds):
        m = base.margin_km(q)
        bad = m < 2 * PAD_KM
        if not bad.any():
            break
        qb = q[bad]
        g = _margin_gradient(base, qb, e)
        n2 = np.maximum((g * g).sum(axis=1), 1e-9)
        q[bad] = qb + ((2 * PAD_KM - m[bad]) / n2)[:, None] * g
    return q


def _margin_gradient(base, q, e: float = 1e-4):
    """Central-difference gradient (n, 3) of the free-space margin at points q (n, 3) km, in one call."""
    d = np.eye(3) * e
    mm = base.margin_km(np.concatenate([q[None] + d[:, None], q[None] - d[:, None]]))  # (6, n)
    return ((mm[:3] - mm[3:]) / (2 * e)).T


def _outward(space, q):
    """Unit gradient of the free-space margin at point q (3,) km (zero where it is flat)."""
    g = _margin_gradient(space.space if hasattr(space, "space") else space, q[None])[0]
    n = float(np.linalg.norm(g))
    return g / n if n > 0 else g


def _band(space, p, sweeps, stop_km=STOP_KM, omega: float = 1.0):
    p = p.copy()
    n = len(p)
    last = np.inf
    moved = np.ones(n, dtype=bool)  # vertices moved since their neighbours' last try
    for _ in range(sweeps):
        for parity in (1, 2):
            i = np.arange(parity, n - 1, 2)
            # a vertex whose neighbours and itself stayed put would fail its move again: skip it
            i = i[moved[i - 1] | moved[i] | moved[i + 1]]
            moved[i] = False
            if not len(i):
                continue
            ok, q = _move(space, p, i, omega)
            p[i[ok]] = q[ok]
            moved[i[ok]] = True
        L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        if last - L < stop_km or not moved.any():
            break
        last = L
    return p


def _move(space, p, i, omega: float = 1.0):
    """Moves of vertices i toward (``omega`` times the way to) their neighbours' midpoint, halved up to
    four times until both legs are free and shorter: (found, new positions)."""
    a, b = p[i - 1], p[i + 1]
    old = np.linalg.norm(a - p[i], axis=1) + np.linalg.norm(p[i] - b, axis=1)
    step = omega * (0.5 * (a + b) - p[i])
    best = p[i].copy()
    frac = np.ones(len(i))
    found = np.zeros(len(i), dtype=bool)
    # a vertex already (nearly) on its neighbours' chord, as the splits of a straight leg are, has
    # nothing to gain: skip its five halvings and their margin evaluations
    idle = np.linalg.norm(step, axis=1) < MIN_STEP_KM
    for _ in range(5):
        live = np.nonzero(~found & ~idle)[0]
        if not len(live):
            break
        q = _push_out(space, p[i[live]] + step[live] * frac[live, None])
        al, bl = a[live], b[live]
        ok = np.linalg.norm(al - q, axis=1) + np.linalg.norm(q - bl, axis=1) < old[live] - 1e-9
        s = np.nonzero(ok)[0]  # only shorter legs are worth the free-space check
        free = _free(space, np.concatenate([al[s], q[s]]), np.concatenate([q[s], bl[s]]))
        ok[s] = free[: len(s)] & free[len(s):]
        best[live[ok]] = q[ok]
        found[live[ok]] = True
        frac[live[~ok]] *= 0.5
    return found, best


def drop_seen(space, p):
    """Drop interior vertices whose neighbours see each other (the chord is shorter and free);
    every other candidate per pass, so two neighbours are never dropped on one test."""
    while len(p) > 2:
        i = np.arange(1, len(p) - 1)
        free = _free(space, p[i - 1], p[i + 1])
        drop = np.zeros(len(p), bool)
        last = -2
        for k in i[free]:
            if k - last >= 2:
                drop[k] = True
                last = k
        if not drop.any():
            break
        p = p[~drop]
    return p


def merge_close(space, p, min_km: float, rounds: int = 200):
    """Legs of ``p`` (km) shorter than ``min_km`` merged away: the two vertices of the shortest such
    leg become one, the first of their midpoint (pushed back into the free space, as the band's
    moves are), either vertex, the midpoint moved 5-40 m outward, whose two legs are free; an end
    of ``p`` stays where it is (its neighbour goes).  A finer band leaves legs shorter than a plane's turn
    radius where it hugs a flank, and there a vertex cannot simply be dropped (the chord would cut
    the flank)."""
    p = np.asarray(p, float).copy()
    stuck = set()
    for _ in range(rounds):
        if len(p) <= 2:
            break
        leg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        order = [j for j in np.argsort(leg) if leg[j] < min_km and j not in stuck]
        if not order:
            break
        j = int(order[0])  # leg j joins p[j] and p[j + 1]
        if j == 0 or j + 1 == len(p) - 1:  # an end is fixed: its neighbour goes
            k = 1 if j == 0 else len(p) - 2
            if len(p) > 3 and _free(space, p[k - 1], p[k + 1])[0]:
                p = np.delete(p, k, axis=0)
                stuck = set()
            else:
                stuck.add(j)
            continue
        mid = _push_out(space, (0.5 * (p[j] + p[j + 1]))[None])[0]
        # the midpoint, either vertex alone, then the midpoint moved 5-40 m out along the margin's
        # gradient (the longer legs' chords sag into a flank or a cylinder's rim by up to ~8 m)
        g = _outward(space, mid)
        cands = np.stack([mid, p[j], p[j + 1]] + [mid + g * d for d in (0.005, 0.01, 0.02, 0.04)])
        a, b = np.repeat(p[j - 1][None], len(cands), 0), np.repeat(p[j + 2][None], len(cands), 0)
        ok = _free(space, a, cands) & _free(space, cands, b)
        if ok.any():
            m = cands[int(np.argmax(ok))]
            p = np.concatenate([p[:j], m[None], p[j + 2:]])
            stuck = set()
        else:
            stuck.add(j)
    return p
