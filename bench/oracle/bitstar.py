"""OMPL's BIT* on the oracle's free space, one vehicle alone (optional: ``pip install .[bench]``).

The state space is the airspace box (km); a state is valid when ``FreeSpace.margin >= 0``; a
motion is valid when it is free when sampled every 20 m (0.5 m inside every limit, as the
reference) and its climb / descent rate at top speed is within the vehicle's limits.  Take-off
and landing legs are the vertical legs of the scenario, added around BIT*'s path.  The budget is
CPU seconds (``time.process_time``), checked by OMPL's termination condition.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .checker import FreeSpace
from .reference import _ends, legs_free

try:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    AVAILABLE, WHY = True, ""
except ImportError as e:  # the optional extra is not installed
    AVAILABLE, WHY = False, f"ompl not installed ({e}); pip install '.[bench]'"


def bitstar(scenario, vehicle, cpu_s: float, seed: int = 1):
    """(path (N, 3) km or None, length km) of BIT* within ``cpu_s`` CPU seconds.

    ``seed`` is not used: these OMPL bindings start their random generator on import and then
    refuse ``RNG.setSeed``, so BIT* runs are not repeatable.
    """
    if not AVAILABLE:
        raise RuntimeError(WHY)
    sp = FreeSpace(scenario)
    S, T, Ga, G = _ends(sp, vehicle)
    space = ob.RealVectorStateSpace(3)
    b = ob.RealVectorBounds(3)
    for i, (lo, hi) in enumerate((sp.x, sp.y, (0.0, sp.z_max))):
        b.setLow(i, float(lo))
        b.setHigh(i, float(hi))
    space.setBounds(b)
    si = ob.SpaceInformation(space)

    def valid(s):
        return bool(sp.margin(np.array([s[0], s[1], s[2]])) >= 0.0)

    class Motion(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest):
            a = np.array([[s1[0], s1[1], s1[2]]])
            c = np.array([[s2[0], s2[1], s2[2]]])
            return bool(legs_free(sp, a, c, vehicle)[0])

    si.setStateValidityChecker(valid)
    mv = Motion(si)
    si.setMotionValidator(mv)
    si.setup()
    start, goal = space.allocState(), space.allocState()
    for i in range(3):
        start[i], goal[i] = float(T[i]), float(Ga[i])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = og.BITstar(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    end = time.process_time() + cpu_s
    status = planner.solve(ob.PlannerTerminationCondition(lambda: time.process_time() >= end))
    if not pdef.hasExactSolution():
        return None, math.inf
    p = pdef.getSolutionPath()
    pts = np.array([[p.getState(i)[k] for k in range(3)] for i in range(p.getStateCount())])
    parts = ([S[None]] if np.linalg.norm(T - S) > 1e-9 else []) + [pts] + ([G[None]] if np.linalg.norm(G - Ga) > 1e-9 else [])
    full = np.vstack(parts)
    del status, mv
    return full, float(np.linalg.norm(np.diff(full, axis=0), axis=1).sum())
