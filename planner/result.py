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
    ground speed that makes the arrivals coincide; ``arrival_s`` = length / speed.
    """

    sysid: int
    path_km: np.ndarray
    length_km: float
    straight_km: float
    speed_m_s: float
    arrival_s: float
    colony_cost: float = math.nan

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
        return cls.from_dict(d, source=path)

    @classmethod
    def from_dict(cls, d: dict, source: str = "plan.json") -> "PlanResult":
        def need(obj, key, where):
            if not isinstance(obj, dict) or key not in obj:
                raise ValueError(f"{source}: {where}missing key {key!r}")
            return obj[key]

        vs = []
        raw = need(d, "vehicles", "")
        if not isinstance(raw, list):
            raise ValueError(f"{source}: 'vehicles' must be a list")
        for i, v in enumerate(raw):
            w = f"vehicles[{i}]: "
            p = np.asarray(need(v, "path_km", w), dtype=float)
            if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.all(np.isfinite(p)):
                raise ValueError(f"{source}: {w}path_km must be a list of at least two [x, y, z] points")
            vs.append(
                VehiclePlan(
                    int(need(v, "sysid", w)),
                    p,
                    float(need(v, "length_km", w)),
                    float(need(v, "straight_km", w)),
                    float(need(v, "speed_m_s", w)),
                    float(need(v, "arrival_s", w)),
                    _unnum(v.get("colony_cost")),
                )
            )
        return cls(
            scenario=str(need(d, "scenario", "")),
            algorithm=str(d.get("algorithm", "")),
            success=bool(d.get("success", True)),
            message=str(d.get("message", "")),
            vehicles=tuple(vs),
            best_sysid=need(d, "best_sysid", ""),
            min_separation_km=_unnum(need(d, "min_separation_km", "")),
            min_separation_margin_km=_unnum(d.get("min_separation_margin_km")),
            arrival_spread_s=_unnum(d.get("arrival_spread_s")),
            history={int(k): list(h) for k, h in d.get("history", {}).items()},
            nit=int(d.get("nit", 0)),
            seconds=float(need(d, "seconds", "")),
            seed=d.get("seed"),
            violations=tuple(d.get("violations", ())),
        )


def _num(x):
    """JSON has no inf/NaN: write them as null."""
    return None if x is None or not math.isfinite(x) else float(x)


def _unnum(x):
    return math.inf if x is None else float(x)
