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
        return cls.from_dict(d, source=path)

    @classmethod
    def from_dict(cls, d: dict, source: str = "plan.json") -> "PlanResult":
        """Build a plan from its JSON form; every key is checked (type, finite, range) and a bad
        one raises ValueError naming ``source`` and the key."""
        def bad(where, key, what):
            raise ValueError(f"{source}: {where}{key!r} {what}")

        def need(obj, key, where=""):
            if not isinstance(obj, dict) or key not in obj:
                raise ValueError(f"{source}: {where}missing key {key!r}")
            return obj[key]

        def num(obj, key, where="", *, optional=False, lo=-math.inf, nullable=False):
            if optional and key not in obj:
                return math.nan
            x = need(obj, key, where)
            if x is None and nullable:
                return math.inf
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < lo:
                bad(where, key, f"must be a finite number{f' >= {lo:g}' if lo > -math.inf else ''}, got {x!r}")
            return float(x)

        def integer(obj, key, where="", lo=0, hi=2**63 - 1, optional=None):
            x = obj.get(key, optional) if optional is not None else need(obj, key, where)
            if isinstance(x, bool) or not isinstance(x, int) or not lo <= x <= hi:
                bad(where, key, f"must be an integer in {lo}..{hi}, got {x!r}")
            return x

        if not isinstance(d, dict):
            raise ValueError(f"{source}: must be a JSON object (a plan.json written by 'gcs plan')")
        if d.get("format") != PLAN_FORMAT or d.get("version") != PLAN_VERSION:
            raise ValueError(f"{source}: not a plan of this tool: 'format' must be {PLAN_FORMAT!r} and 'version' "
                             f"{PLAN_VERSION}, got {d.get('format')!r} and {d.get('version')!r}")
        for key in ("scenario", "algorithm", "message"):
            if key in d and not isinstance(d[key], str):
                bad("", key, f"must be a string, got {d[key]!r}")
        need(d, "scenario")
        if not isinstance(need(d, "success"), bool):
            bad("", "success", f"must be true or false, got {d['success']!r}")
        vs, seen = [], set()
        raw = need(d, "vehicles")
        if not isinstance(raw, list) or not raw:
            raise ValueError(f"{source}: 'vehicles' must be a non-empty list")
        for i, v in enumerate(raw):
            w = f"vehicles[{i}]: "
            if not isinstance(v, dict):
                raise ValueError(f"{source}: {w}must be an object")
            sysid = integer(v, "sysid", w, 1, 255)
            if sysid in seen:
                bad(w, "sysid", f"{sysid} appears twice")
            seen.add(sysid)
            try:
                p = np.asarray(need(v, "path_km", w), dtype=float)
            except (TypeError, ValueError):
                p = np.zeros((0,))
            if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.all(np.isfinite(p)):
                raise ValueError(f"{source}: {w}path_km must be a list of at least two [x, y, z] points")
            delay = num(v, "start_delay_s", w, lo=0) if "start_delay_s" in v else 0.0
            hold = integer(v, "hold_vertex", w, 0, len(p) - 2, optional=0)
            vs.append(VehiclePlan(sysid, p, num(v, "length_km", w, lo=0), num(v, "straight_km", w, lo=0),
                                  num(v, "speed_m_s", w, lo=0), num(v, "arrival_s", w, lo=0),
                                  _unnum(v.get("colony_cost")) if _ok_num(v.get("colony_cost")) else math.nan,
                                  delay, hold))
        hist = d.get("history", {})
        if not isinstance(hist, dict) or not all(
                isinstance(k, str) and k.isdigit() and isinstance(h, list) and all(_ok_num(c) for c in h)
                for k, h in hist.items()):
            bad("", "history", "must be an object {sysid: [route cost km, ...]}")
        best = d.get("best_sysid")
        if best is not None and best not in seen:
            bad("", "best_sysid", f"must be one of the vehicles' sysids or null, got {best!r}")
        seed = d.get("seed")
        if seed is not None:
            integer(d, "seed")
        viol = d.get("violations", [])
        if not isinstance(viol, list) or not all(isinstance(x, str) for x in viol):
            bad("", "violations", "must be a list of strings")
        return cls(
            scenario=d["scenario"],
            algorithm=d.get("algorithm", ""),
            success=d["success"],
            message=d.get("message", ""),
            vehicles=tuple(vs),
            best_sysid=best,
            min_separation_km=num(d, "min_separation_km", nullable=True),
            min_separation_margin_km=_unnum(d.get("min_separation_margin_km")) if _ok_num(
                d.get("min_separation_margin_km")) else math.inf,
            arrival_spread_s=_unnum(d.get("arrival_spread_s")) if _ok_num(d.get("arrival_spread_s")) else math.inf,
            history={int(k): [float(c) for c in h] for k, h in hist.items()},
            nit=integer(d, "nit", optional=0),
            seconds=num(d, "seconds", lo=0),
            seed=seed,
            violations=tuple(viol),
        )


def _ok_num(x) -> bool:
    """A JSON number (not a bool) that is finite, or null."""
    return x is None or (not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x))


def _num(x):
    """JSON has no inf/NaN: write them as null."""
    return None if x is None or not math.isfinite(x) else float(x)


def _unnum(x):
    return math.inf if x is None else float(x)
