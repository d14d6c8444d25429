"""Differential evolution over the colonies' pheromone matrices: eqs. (14)-(15) for a colony's
trial matrix, and the greedy selection of eq. (16).  Every draw from the generator passed in."""
from __future__ import annotations

import numpy as np


def de_trial_values(taus: np.ndarray, i: int, active, F: float, CR: float, tau_min: float, tau_max: float, rng,
                    mutate: bool = True) -> np.ndarray:
    """Eqs. (14)-(15) for colony ``i``'s trial matrix, on the entries ``active`` (flat indices into
    one colony's matrix; None: all) only.  [choice] Where every colony's pheromone is equal (edges
    no best ant of any colony has used), the mutant equals the target, t + F (t - t) = t, so the
    trial does too whatever the crossover draws: only the other entries are drawn and computed.
    Returns the trial's values at ``active`` (clamped to [tau_min, tau_max]); ``mutate`` False
    (fewer than three colonies) takes the target as the mutant.  The draws, in this order: r1, r2,
    r3 (``rng.choice``, distinct; none without ``mutate``), one uniform per active entry (crossed
    where <= CR), the forced entry (``rng.integers`` over the whole matrix)."""
    flat = taus.reshape(len(taus), -1)
    sel = slice(None) if active is None else active
    tgt = flat[i, sel]
    if mutate:
        r1, r2, r3 = (int(v) for v in rng.choice(len(taus), size=3, replace=False))
        mut = flat[r2, sel] - flat[r3, sel]
        mut *= F
        mut += flat[r1, sel]
    else:
        mut = tgt
    mask = rng.random(len(tgt)) <= CR
    forced = int(rng.integers(flat.shape[1]))  # the one entry always from the mutant (eq. 15)
    if active is None:
        mask[forced] = True
    else:
        mask |= active == forced
    out = np.where(mask, mut, tgt)
    return np.clip(out, tau_min, tau_max, out=out)


def de_select(L_best1: float, L_best2: float) -> bool:
    """Eq. (16): greedy selection; True means keep the trial matrix (its best route is shorter)."""
    return bool(L_best2 < L_best1)
