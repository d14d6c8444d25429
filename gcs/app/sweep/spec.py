"""What a sweep's SPEC.toml says, checked (pydantic), expanded into runs with stable keys, and
the spec's hash (its settings and the bytes of every scenario it names, terrain included).

A run is a plan (a scenario, an algorithm, a seed, parameter overrides) or one Monte-Carlo
flight of such a plan on mock vehicles.  The grid crosses ``scenarios`` x ``algorithms`` x
``seeds`` x every ``[params]`` list; ``[[run]]`` tables add runs one by one.  A run's key names
what it is (``paper_scenario2/mmaco-de/seed3/ants=5``, ``.../flight2``), so the same spec gives
the same keys, and a results table can tell which runs it holds.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import tomllib
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from planner import ScenarioError, scenario_from_dict

from ..errors import InputError
from .seeds import run_seed

Algorithm = Literal["mmaco-de", "mmaco", "aco"]
Seed = Annotated[int, Field(ge=0, le=2**63 - 1)]
Ants = Annotated[int, Field(ge=1, le=1000)]
Iterations = Annotated[int, Field(ge=1, le=10000)]
GridKm = Annotated[float, Field(ge=0.05, le=10)]
Tolerance = Annotated[float, Field(ge=0, le=600)]
# where each override goes in a scenario file: (table, key)
OVERRIDES = {"ants": ("algorithm", "ants"), "iterations": ("algorithm", "iterations"),
             "grid_km": ("algorithm", "grid_km"), "schedule_tolerance_s": ("constraints", "schedule_tolerance_s")}


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Params(_Table):
    """Parameter overrides, each a list of values crossed in the grid (absent: the scenario's own)."""

    ants: list[Ants] | None = Field(None, min_length=1)
    iterations: list[Iterations] | None = Field(None, min_length=1)
    grid_km: list[GridKm] | None = Field(None, min_length=1)
    schedule_tolerance_s: list[Tolerance] | None = Field(None, min_length=1)


class ListedRun(_Table):
    """One ``[[run]]``: a scenario (path relative to the spec), a seed, and optional settings."""

    scenario: str
    seed: Seed
    algorithm: Algorithm | None = None
    ants: Ants | None = None
    iterations: Iterations | None = None
    grid_km: GridKm | None = None
    schedule_tolerance_s: Tolerance | None = None


def _range(lo: float, hi: float):
    """A [low, high] pair within lo..hi, low <= high: a uniform draw per flight."""
    return Annotated[tuple[Annotated[float, Field(ge=lo, le=hi)], Annotated[float, Field(ge=lo, le=hi)]],
                     Field(description=f"[low, high] within {lo:g}..{hi:g}")]


class MonteCarlo(_Table):
    """Monte-Carlo flights of every plan on mock vehicles: ``flights`` per plan, each with its own
    draws, uniform in each [low, high] (the same value twice: no spread)."""

    flights: int = Field(ge=1, le=100000)
    seeds: list[Seed] | None = Field(None, min_length=1)  # fly only the plans of these seeds (None: all)
    speedup: float = Field(100.0, gt=0, le=1000)
    wind_speed_m_s: _range(0, 60) = (0.0, 0.0)
    wind_from_deg: _range(0, 360) = (0.0, 360.0)
    turbulence_m_s: _range(0, 20) = (0.0, 0.0)
    gust_m_s: _range(0, 40) = (0.0, 0.0)
    start_delay_s: _range(0, 600) = (0.0, 0.0)
    link_loss: _range(0, 0.5) = (0.0, 0.0)

    @model_validator(mode="after")
    def _ordered(self):
        for name in ("wind_speed_m_s", "wind_from_deg", "turbulence_m_s", "gust_m_s", "start_delay_s", "link_loss"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{name}: low {lo:g} is above high {hi:g}")
        return self


class SweepSpec(_Table):
    """A whole SPEC.toml."""

    name: str = Field("sweep", min_length=1)
    scenarios: list[str] = []
    algorithms: list[Algorithm] | None = Field(None, min_length=1)
    seeds: Annotated[int, Field(ge=1, le=100000)] | list[Seed] = 1
    params: Params = Params()
    run: list[ListedRun] = []
    montecarlo: MonteCarlo | None = None

    @model_validator(mode="after")
    def _some_runs(self):
        if not self.scenarios and not self.run:
            raise ValueError("no runs: give 'scenarios' (a grid) or [[run]] tables")
        if isinstance(self.seeds, list) and not self.seeds:
            raise ValueError("seeds: an empty list")
        return self

    def seed_list(self) -> list[int]:
        """``seeds = N`` is seeds 1..N; a list is itself."""
        return list(range(1, self.seeds + 1)) if isinstance(self.seeds, int) else list(self.seeds)


@dataclass(frozen=True)
class PlanRun:
    """One plan: the scenario's name, the algorithm (None: the scenario's own), the planner's seed
    and the scenario settings it changes ({table: {key: value}}, checked against the scenario)."""

    key: str
    scenario: str
    algorithm: str | None
    seed: int
    overrides: tuple = ()  # ((name, value), ...) as the spec gave them, for the row and the label
    changes: tuple = ()  # ((table, key, value), ...): what differs from the scenario as loaded

    def apply(self, scenario):
        """``scenario`` with this run's algorithm, seed and overrides (already validated)."""
        tables: dict[str, dict] = {}
        for table, k, v in self.changes:
            tables.setdefault(table, {})[k] = v
        tables.setdefault("algorithm", {})["seed"] = self.seed
        if self.algorithm:
            tables["algorithm"]["name"] = self.algorithm
        return scenario.replace(**tables)

    @property
    def variant(self) -> str:
        """The algorithm and overrides, e.g. ``mmaco-de ants=5`` (what the summary groups by)."""
        return " ".join([self.algorithm or "own"] + [f"{k}={_fmt(v)}" for k, v in self.overrides])


@dataclass(frozen=True)
class FlightRun:
    """One Monte-Carlo flight of a plan, with its draws (m/s, deg, s, probability)."""

    key: str
    plan: PlanRun
    index: int
    speedup: float
    wind_speed_m_s: float
    wind_from_deg: float
    turbulence_m_s: float
    gust_m_s: float
    link_loss: float
    start_delays_s: tuple = ()  # ((sysid, s), ...)
    mock_seed: int = 0


@dataclass
class Sweep:
    """A loaded spec: its runs, the scenarios they need (by name, as loaded), and its hash."""

    spec: SweepSpec
    source: str
    scenarios: dict = field(default_factory=dict)  # name -> planner.Scenario
    plans: list[PlanRun] = field(default_factory=list)
    flights: list[FlightRun] = field(default_factory=list)
    spec_hash: str = ""

    @property
    def total(self) -> int:
        return len(self.plans) + len(self.flights)


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def read_spec(path) -> SweepSpec:
    """The spec file checked; any problem is one :class:`InputError` line naming the key."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, expected a sweep spec .toml") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not valid TOML: {e}") from None
    return spec_from_dict(doc, path)


def spec_from_dict(doc: dict, source: str = "<spec>") -> SweepSpec:
    try:
        return SweepSpec.model_validate(doc)
    except ValidationError as e:
        errs = e.errors()
        first = errs[0]
        where = ".".join(str(p) for p in first["loc"]) or "spec"
        msg = first["msg"].removeprefix("Value error, ")
        more = f" (+{len(errs) - 1} more)" if len(errs) > 1 else ""
        raise InputError(f"{source}: {where}: {msg}{more}") from None


def load_sweep(spec: SweepSpec | str | os.PathLike, base_dir=None) -> Sweep:
    """The spec (a file, or a :class:`SweepSpec` whose paths are relative to ``base_dir``) with
    its scenarios loaded, every run expanded and checked, and its hash."""
    if isinstance(spec, SweepSpec):
        source, base = "<spec>", os.path.abspath(base_dir or os.getcwd())
    else:
        source = os.fspath(spec)
        spec, base = read_spec(source), os.path.dirname(os.path.abspath(source))
    sw = Sweep(spec, source)
    files = _scenario_files(spec, base, source)
    docs = {name: _read_doc(p) for name, p in files.items()}
    sw.scenarios = {name: _scenario(doc, files[name]) for name, doc in docs.items()}
    sw.spec_hash = spec_hash(spec, files, sw.scenarios)
    sw.plans = _plan_runs(spec, files, docs, sw.scenarios)
    if len({r.key for r in sw.plans}) != len(sw.plans):
        raise InputError(f"{source}: the same run is listed twice (a [[run]] repeats one of the grid or another)")
    if spec.montecarlo is not None:
        mc = spec.montecarlo
        sw.flights = [f for r in sw.plans if mc.seeds is None or r.seed in mc.seeds
                      for f in flight_runs(r, mc, sw.scenarios[r.scenario], sw.spec_hash)]
    return sw


def _scenario_files(spec: SweepSpec, base: str, source: str) -> dict[str, str]:
    """{name: absolute path}: a scenario's name is its file's stem (unique within a sweep)."""
    out: dict[str, str] = {}
    for p in list(spec.scenarios) + [r.scenario for r in spec.run]:
        full = os.path.normpath(os.path.join(base, os.path.expanduser(p)))
        name = os.path.splitext(os.path.basename(full))[0]
        if out.setdefault(name, full) != full:
            raise InputError(f"{source}: two scenarios named {name!r} ({out[name]} and {full}): rename one file")
    return out


def _read_doc(path: str) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file (a scenario of the sweep)") from None
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read the scenario: {e}") from None


def _scenario(doc: dict, path: str, changes: dict | None = None):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in doc.items()}
    for (table, key), v in (changes or {}).items():
        d.setdefault(table, {})[key] = v
    try:
        return scenario_from_dict(d, source=path)
    except ScenarioError as e:
        why = " with " + ", ".join(f"{k} = {_fmt(v)}" for (_, k), v in changes.items()) if changes else ""
        raise InputError(f"{e}{why}") from None


def spec_hash(spec: SweepSpec, files: dict[str, str], scenarios: dict) -> str:
    """sha256 (hex, 16 digits) of the spec's settings and every scenario's file and terrain."""
    h = hashlib.sha256(json.dumps(spec.model_dump(mode="json", exclude={"scenarios", "run"}), sort_keys=True).encode())
    runs = [r.model_dump(mode="json", exclude={"scenario"}) | {"scenario": _stem(r.scenario)} for r in spec.run]
    h.update(json.dumps([[_stem(s) for s in spec.scenarios], runs], sort_keys=True).encode())
    for name in sorted(files):
        h.update(name.encode())
        with open(files[name], "rb") as f:
            h.update(f.read())
        heights = getattr(scenarios[name].terrain, "heights_km", None)
        if heights is not None:
            h.update(np.ascontiguousarray(heights, dtype=float).tobytes())
    return h.hexdigest()[:16]


def _stem(p: str) -> str:
    return os.path.splitext(os.path.basename(p))[0]


def _plan_runs(spec: SweepSpec, files, docs, scenarios) -> list[PlanRun]:
    grid = [(k, list(v)) for k, v in spec.params.model_dump().items() if v is not None]
    out = []
    changes: dict = {}  # (name, overrides) -> changes, each variant loaded and checked once
    for p in spec.scenarios:
        name = _stem(p)
        for alg, seed, combo in itertools.product(spec.algorithms or [None], spec.seed_list(),
                                                  itertools.product(*[v for _, v in grid])):
            over = tuple(zip([k for k, _ in grid], combo))
            out.append(_plan_run(name, alg, seed, over, _changes(name, over, files, docs, scenarios, changes)))
    for r in spec.run:
        over = tuple((k, getattr(r, k)) for k in OVERRIDES if getattr(r, k) is not None)
        name = _stem(r.scenario)
        out.append(_plan_run(name, r.algorithm, r.seed, over, _changes(name, over, files, docs, scenarios, changes)))
    return out


def _plan_run(name, alg, seed, over, changes) -> PlanRun:
    key = "/".join([name, alg or "own", f"seed{seed}"] + [f"{k}={_fmt(v)}" for k, v in over])
    return PlanRun(key, name, alg, int(seed), over, changes)


def _changes(name, over, files, docs, scenarios, cache) -> tuple:
    """((table, key, value), ...): the settings of the scenario ``name`` with the overrides
    ``over`` applied that differ from the scenario as loaded (a grid_km also moves grid_z_km
    when the file leaves it to its default), the variant checked as a scenario file is."""
    if not over:
        return ()
    if (name, over) not in cache:
        variant, base = _scenario(docs[name], files[name], {OVERRIDES[k]: v for k, v in over}), scenarios[name]
        cache[(name, over)] = tuple((t, k, getattr(getattr(variant, t), k)) for t in ("algorithm", "constraints")
                                    for k in getattr(variant, t).__dataclass_fields__
                                    if getattr(getattr(variant, t), k) != getattr(getattr(base, t), k))
    return cache[(name, over)]


def flight_runs(run: PlanRun, mc: MonteCarlo, scenario, spec_hash_: str) -> list[FlightRun]:
    """The Monte-Carlo flights of one plan run, each drawn from its own seed (spec hash + key)."""
    out = []
    for i in range(mc.flights):
        key = f"{run.key}/flight{i}"
        rng = np.random.default_rng(run_seed(spec_hash_, key))

        def draw(pair):
            lo, hi = pair
            return float(rng.uniform(lo, hi)) if hi > lo else float(lo)

        wind, frm, turb, gust, loss = (draw(p) for p in (mc.wind_speed_m_s, mc.wind_from_deg, mc.turbulence_m_s,
                                                          mc.gust_m_s, mc.link_loss))
        delays = tuple((v.sysid, round(draw(mc.start_delay_s), 3)) for v in scenario.vehicles)
        out.append(FlightRun(key, run, i, mc.speedup, round(wind, 3), round(frm % 360.0, 2), round(turb, 3),
                             round(gust, 3), round(loss, 4), delays, int(rng.integers(0, 2**31 - 1))))
    return out
