"""PlanResult: what the planner returns, and its ``plan.json`` form that other tools read."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

PLAN_FORMAT = "mmaco-gcs-plan"
PLAN_VERSION = 1


@dataclass(frozen=True, eq=False)
class VehiclePlan:
    """One UAV's planned path.

    ``path_km`` is an (N, 3) array of local x, y, z in km; ``length_km`` its polyline length;
    ``straight_km`` the straight-line lower bound |goal - start|; ``speed_m_s`` the commanded
    ground speed that makes the arrivals coincide; ``start_delay_s`` a hold (s) at vertex
    ``hold_vertex`` (1: the top of a vertical take-off leg, 0: the start) before flying on, so
    ``arrival_s`` = start_delay_s + length / speed.
    """

    sysid: int
    path_km: np.ndarray
    length_km: float
    straight_km: float
    speed_m_s: float
    arrival_s: float
    colony_cost: float = math.nan
    start_delay_s: float = 0.0
    hold_vertex: int = 0

    @property
    def efficiency(self) -> float:
        """length / straight-line bound (1.0 is the bound itself)."""
        return self.length_km / self.straight_km if self.straight_km > 0 else math.inf


@dataclass(frozen=True, eq=False)
class PlanResult:
    """The outcome of :func:`planner.plan` (a failure is a result with ``success = False``).

    ``history[sysid]`` is the best route cost (km) after each iteration, per colony (the data of
    the paper's figures 7 and 9).  ``best_sysid`` answers the paper's mission question: which
    colony reaches its target best (lowest length / straight-line bound).
    """

    scenario: str
    algorithm: str
    success: bool
    message: str
    vehicles: tuple[VehiclePlan, ...]
    best_sysid: int | None
    min_separation_km: float
    min_separation_margin_km: float
    arrival_spread_s: float
    history: dict[int, list[float]]
    nit: int
    seconds: float
    seed: int | None = None
    violations: tuple[str, ...] = field(default_factory=tuple)
    de_changed_fraction: float = math.nan  # mean share of pheromone entries a DE trial matrix changes
    de_acceptance: float = math.nan  # share of DE trial matrices kept by greedy selection (eq. 16)
    ant_evaluations: int = 0  # ant routes built and costed, trial walks included

    def vehicle(self, sysid: int) -> VehiclePlan:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(sysid)

    # ---------------------------------------------------------------- plan.json
    def to_dict(self) -> dict:
        return {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "scenario": self.scenario,
            "algorithm": self.algorithm,
            "success": self.success,
            "message": self.message,
            "best_sysid": self.best_sysid,
            "min_separation_km": _num(self.min_separation_km),
            "min_separation_margin_km": _num(self.min_separation_margin_km),
            "arrival_spread_s": _num(self.arrival_spread_s),
            "nit": self.nit,
            "seconds": self.seconds,
            "seed": self.seed,
            "violations": list(self.violations),
            "vehicles": [
                {
                    "sysid": v.sysid,
                    "path_km": [[float(c) for c in p] for p in np.asarray(v.path_km)],
                    "length_km": v.length_km,
                    "straight_km": v.straight_km,
                    "speed_m_s": v.speed_m_s,
                    "arrival_s": v.arrival_s,
                    "colony_cost": _num(v.colony_cost),
                    "start_delay_s": v.start_delay_s,
                    "hold_vertex": v.hold_vertex,
                }
                for v in self.vehicles
            ],
            "history": {str(k): [float(c) for c in h] for k, h in self.history.items()},
        }

    def save(self, path) -> None:
        """Write ``plan.json`` atomically (a temp file renamed over the target)."""
        path = os.fspath(path)
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(self.to_dict(), f, indent=1)
            f.write("\n")
        os.replace(tmp, path)

    @classmethod
    def load(cls, path) -> "PlanResult":
        """Read ``plan.json``; a malformed file raises ValueError naming the file and key."""
        path = os.fspath(path)
        try:
            with open(path) as f:
                d = json.load(f)
        except FileNotFoundError:
            raise ValueError(f"{path}: no such file") from None
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: not valid JSON: line {e.lineno}: {e.msg}") from None
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not UTF-8 text (a plan.json written by 'gcs plan')") from None
        except RecursionError:
            raise ValueError(f"{path}: not a plan.json: JSON nested too deeply") from None
        except OSError as e:
            raise ValueError(f"{path}: cannot read: {e.strerror or e}") from None
        return cls.from_dict(d, source=path)

    @classmethod
    def from_dict(cls, d: dict, source: str = "plan.json") -> "PlanResult":
        """Build a plan from its JSON form; every key is checked against the schema
        (:mod:`planner.plan_schema`: type, finite, range, unknown keys) and a bad one raises
        ValueError naming ``source`` and the key."""
        from .plan_schema import validate_plan_json  # deferred: pydantic costs ~0.2 s at import

        m = validate_plan_json(d, source)
        vs = tuple(VehiclePlan(v.sysid, np.asarray(v.path_km, dtype=float), v.length_km, v.straight_km, v.speed_m_s,
                               v.arrival_s, math.nan if v.colony_cost is None else v.colony_cost,
                               v.start_delay_s, v.hold_vertex) for v in m.vehicles)
        return cls(
            scenario=m.scenario,
            algorithm=m.algorithm,
            success=m.success,
            message=m.message,
            vehicles=vs,
            best_sysid=m.best_sysid,
            min_separation_km=_unnum(m.min_separation_km),
            min_separation_margin_km=_unnum(m.min_separation_margin_km),
            arrival_spread_s=_unnum(m.arrival_spread_s),
            history={int(k): [float(c) for c in h] for k, h in m.history.items()},
            nit=m.nit,
            seconds=m.seconds,
            seed=m.seed,
            violations=tuple(m.violations),
        )


def _num(x):
    """JSON has no inf/NaN: write them as null."""
    return None if x is None or not math.isfinite(x) else float(x)


def _unnum(x):
    return math.inf if x is None else float(x)
