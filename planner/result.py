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
    """One UAV's planned path and schedule.

    ``path_km`` is an (N, 3) array of local x, y, z in km; ``length_km`` its polyline length;
    ``straight_km`` the straight-line lower bound |goal - start|; ``start_delay_s`` a hold (s) at
    vertex ``hold_vertex`` (1: the top of a vertical take-off leg, 0: the start) before flying on.
    Leg i (vertex i to i + 1) is flown at ground speed ``leg_ground_speed_m_s[i]`` (m/s, along the
    leg, wind included) with airspeed ``leg_airspeed_m_s[i]`` (what it flies through the air);
    a plane's mission commands the airspeed, a copter's the ground speed
    (:meth:`command_speeds_m_s`).  ``speed_m_s`` is the mean ground speed, length / (arrival_s -
    start_delay_s), so ``arrival_s`` = start_delay_s + length / speed; a plan without per-leg
    speeds (an older plan.json) flies every leg at ``speed_m_s``, in still air.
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
    leg_ground_speed_m_s: tuple[float, ...] = ()
    leg_airspeed_m_s: tuple[float, ...] = ()

    @property
    def efficiency(self) -> float:
        """length / straight-line bound (1.0 is the bound itself)."""
        return self.length_km / self.straight_km if self.straight_km > 0 else math.inf

    def ground_speeds_m_s(self) -> np.ndarray:
        """Ground speed (m/s) of each leg (len(path_km) - 1 of them)."""
        n = len(self.path_km) - 1
        return np.asarray(self.leg_ground_speed_m_s, float) if len(self.leg_ground_speed_m_s) == n \
            else np.full(n, float(self.speed_m_s))

    def airspeeds_m_s(self) -> np.ndarray:
        """Airspeed (m/s) of each leg (still air: its ground speed)."""
        n = len(self.path_km) - 1
        return np.asarray(self.leg_airspeed_m_s, float) if len(self.leg_airspeed_m_s) == n \
            else self.ground_speeds_m_s()

    def command_speeds_m_s(self, vehicle_type: str) -> np.ndarray:
        """The speed each leg's mission commands (DO_CHANGE_SPEED): a plane's airspeed (ArduPlane
        flies airspeed), a copter's ground speed (ArduCopter's WPNAV_SPEED)."""
        return self.airspeeds_m_s() if vehicle_type == "plane" else self.ground_speeds_m_s()

    def vertex_times_s(self) -> np.ndarray:
        """Time (s after take-off) at which it reaches each vertex; it leaves ``hold_vertex``
        ``start_delay_s`` later."""
        p = np.asarray(self.path_km, float)
        t = np.concatenate([[0.0], np.cumsum(1000.0 * np.linalg.norm(np.diff(p, axis=0), axis=1)
                                             / self.ground_speeds_m_s())])
        t[self.hold_vertex + 1:] += self.start_delay_s
        return t


@dataclass(frozen=True)
class PairSlip:
    """The schedule margin of two UAVs: ``slip_s`` the largest shift (s) of either one's whole
    schedule, earlier or later, that keeps them d_ss(t) apart (inf: their paths never come that
    close, they are separated in space); ``by`` is "space" or "time" (only the schedule keeps them
    apart)."""

    sysids: tuple[int, int]
    slip_s: float

    @property
    def by(self) -> str:
        return "space" if math.isinf(self.slip_s) else "time"


@dataclass(frozen=True)
class Wind:
    """The wind a plan was made for (``[environment]``): m/s, the compass direction it blows from."""

    speed_m_s: float = 0.0
    from_deg: float = 0.0
    gust_m_s: float = 0.0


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
    # the schedule: the margin asked for and kept (s), per pair; the mission time against its bound
    schedule_tolerance_s: float = 0.0
    tolerated_slip_s: float = math.inf
    pair_slips: tuple[PairSlip, ...] = ()
    mission_time_s: float = math.nan  # take-off to the common arrival (s)
    mission_lower_bound_s: float = math.nan  # the longest straight line at top ground speed (s)
    wind: Wind = field(default_factory=Wind)

    def vehicle(self, sysid: int) -> VehiclePlan:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(sysid)

    @property
    def time_separated(self) -> tuple[PairSlip, ...]:
        """The pairs only the schedule keeps apart (their paths come within d_ss of each other)."""
        return tuple(p for p in self.pair_slips if p.by == "time")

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
            "schedule_tolerance_s": self.schedule_tolerance_s,
            "tolerated_slip_s": _num(self.tolerated_slip_s),
            "pair_slips": [{"sysids": list(p.sysids), "slip_s": _num(p.slip_s), "by": p.by} for p in self.pair_slips],
            "mission_time_s": _num(self.mission_time_s),
            "mission_lower_bound_s": _num(self.mission_lower_bound_s),
            "wind": {"speed_m_s": self.wind.speed_m_s, "from_deg": self.wind.from_deg, "gust_m_s": self.wind.gust_m_s},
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
                    "leg_ground_speed_m_s": [float(x) for x in v.ground_speeds_m_s()],
                    "leg_airspeed_m_s": [float(x) for x in v.airspeeds_m_s()],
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
                               v.start_delay_s, v.hold_vertex, tuple(v.leg_ground_speed_m_s),
                               tuple(v.leg_airspeed_m_s)) for v in m.vehicles)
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
            schedule_tolerance_s=m.schedule_tolerance_s,
            tolerated_slip_s=_unnum(m.tolerated_slip_s),
            pair_slips=tuple(PairSlip(tuple(p.sysids), _unnum(p.slip_s)) for p in m.pair_slips),
            mission_time_s=_unnum(m.mission_time_s, math.nan),
            mission_lower_bound_s=_unnum(m.mission_lower_bound_s, math.nan),
            wind=Wind(m.wind.speed_m_s, m.wind.from_deg, m.wind.gust_m_s),
        )


def _num(x):
    """JSON has no inf/NaN: write them as null."""
    return None if x is None or not math.isfinite(x) else float(x)


def _unnum(x, missing=math.inf):
    return missing if x is None else float(x)
