"""Stage 3, flyable paths: each vehicle's own shortest flyable path (separation is stage 4's)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .own import own_path


@dataclass(frozen=True, eq=False)
class FlyablePaths:
    """Stage 3's output: per vehicle its ``paths`` (N, 3) km and ``reasons`` ("" where the path keeps
    every flight limit, else why not); ``reserve[k]`` = (path, reason) from vehicle k's colonies'
    own routes where the corridor pool's path won (stage 4 falls back to it)."""

    paths: tuple[np.ndarray, ...]
    reasons: tuple[str, ...]
    reserve: dict


def flyable_paths(setup, colonies) -> FlyablePaths:
    """Every vehicle's own flyable path from its colonies' best routes (the corridor pool walks
    with the set-up's ``pool`` stream)."""
    paths, reasons, reserve = [], [], {}
    for k in range(len(setup.problem.scenario.vehicles)):
        p, why, spare = own_path(setup.problem, colonies, k, setup.streams.pool)
        paths.append(p)
        reasons.append(why)
        if spare is not None:
            reserve[k] = spare
    return FlyablePaths(tuple(paths), tuple(reasons), reserve)
