"""The separation shortfall of a path to vehicles already fixed: the score (km^2) that cooperative
smoothing never worsens and the local repairs lower to zero (eqs. 1-2, sampled)."""
from __future__ import annotations

import numpy as np

from ..problem.geometry import arc_lengths_km, path_length_km
from ..scenario import Scenario
from .pairs import SEPARATION_TOL_KM, positions_at


def shortfall_fn(scenario: Scenario, others, n: int = 800, timing=None):
    """``f(path) -> km^2``: integral over the path of max(0, d_ss - distance) to each fixed path.

    Without ``timing``, positions are compared at equal fractions of flight time; with equal
    arrival times and constant speeds from t = 0 that is equal fractions of path length.  With
    ``timing = (T, others' (speed, delay, hold) list, own (delay, hold))`` positions are compared
    at equal times t = f T, the path under test flown at the speed that arrives at T after its delay."""
    c = scenario.constraints
    # include both sides of T_lm so the step of d_ss(t) is sampled exactly where it bites
    # denser near the end too: the UAVs converge on their goals there
    f = np.unique(np.concatenate([np.linspace(0.0, 1.0, n), np.linspace(0.97, 1.0, n // 8),
                                  np.linspace(0.995, 1.0, 50), [c.final_phase_fraction]]))
    need = np.where(f <= c.final_phase_fraction + 1e-9, c.safe_distance_km, c.final_safe_distance_km)
    wgt = np.gradient(f)  # quadrature weights for the uneven samples
    if timing is None:
        fixed = [_at_fractions(np.asarray(p, float), f) for p in others]

        def at(path):
            return _at_fractions(path, f)
    else:
        T, tms, (dk, hk) = timing
        fixed = [positions_at(np.asarray(p, float), v, f * T, d, h) for p, (v, d, h) in zip(others, tms)]

        def at(path):
            return positions_at(path, 1000.0 * path_length_km(path) / max(T - dk, 1e-9), f * T, dk, hk)

    def per_sample(path):
        q = at(path)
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
