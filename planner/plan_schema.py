"""The ``plan.json`` schema (pydantic): every key of the file :meth:`PlanResult.to_dict` writes.

Each field states its rule once, in its ``description``; a value that breaks it is reported as
``"<file>: <where>'<key>' <rule>, got <value>"`` (one line), an unknown key with the nearest
valid one, cross-key rules (a sysid twice, ``best_sysid`` one of the vehicles, ``hold_vertex`` a
vertex of the path) by the model validators.  ``PlanResult.from_dict`` validates with
:func:`validate_plan_json` and builds the plan from the validated model.
"""
from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictInt, StrictStr, ValidationError, model_validator

from .validation import nearest

PLAN_FORMAT = "mmaco-gcs-plan"
PLAN_VERSION = 1

_NUM = "must be a finite number"
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0)]
Point = Annotated[list[Finite], Field(min_length=3, max_length=3)]


def _d(text: str, **kw):
    return Field(description=text, **kw)


class VehicleJson(BaseModel):
    """``vehicles[i]`` of plan.json (units as in :class:`planner.result.VehiclePlan`)."""

    model_config = ConfigDict(extra="forbid")
    sysid: Annotated[StrictInt, Field(ge=1, le=255)] = _d("must be an integer in 1..255")
    path_km: Annotated[list[Point], Field(min_length=2)] = _d("must be a list of at least two [x, y, z] points "
                                                              "(km, finite)")
    length_km: NonNeg = _d(f"{_NUM} >= 0")
    straight_km: NonNeg = _d(f"{_NUM} >= 0")
    speed_m_s: NonNeg = _d(f"{_NUM} >= 0")
    arrival_s: NonNeg = _d(f"{_NUM} >= 0")
    colony_cost: Optional[Finite] = _d(f"{_NUM} or null", default=None)
    start_delay_s: NonNeg = _d(f"{_NUM} >= 0", default=0.0)
    hold_vertex: Annotated[StrictInt, Field(ge=0)] = _d("must be an integer >= 0 (a vertex of path_km)", default=0)
    leg_ground_speed_m_s: list[Positive] = _d("must be a list of numbers > 0 (m/s), one per leg",
                                               default_factory=list)
    leg_airspeed_m_s: list[NonNeg] = _d("must be a list of numbers >= 0 (m/s), one per leg", default_factory=list)

    @model_validator(mode="after")
    def _hold_on_path(self):
        if self.hold_vertex > len(self.path_km) - 2:
            raise ValueError(f"'hold_vertex' must be an integer in 0..{len(self.path_km) - 2}, got {self.hold_vertex}")
        legs = len(self.path_km) - 1
        for name in ("leg_ground_speed_m_s", "leg_airspeed_m_s"):
            n = len(getattr(self, name))
            if n not in (0, legs):
                raise ValueError(f"'{name}' must hold one speed per leg ({legs}), got {n}")
        return self


class PairSlipJson(BaseModel):
    """``pair_slips[i]``: two sysids, their tolerated slip (s, null: inf) and what separates them."""

    model_config = ConfigDict(extra="forbid")
    sysids: Annotated[list[Annotated[StrictInt, Field(ge=1, le=255)]], Field(min_length=2, max_length=2)] = _d(
        "must be a list of two sysids")
    slip_s: Optional[NonNeg] = _d(f"{_NUM} >= 0 or null (no shift breaks them)", default=None)
    by: Literal["space", "time"] = _d("must be 'space' or 'time'")


class WindJson(BaseModel):
    """``wind``: the wind the plan was made for."""

    model_config = ConfigDict(extra="forbid")
    speed_m_s: NonNeg = _d(f"{_NUM} >= 0", default=0.0)
    from_deg: Finite = _d(_NUM, default=0.0)
    gust_m_s: NonNeg = _d(f"{_NUM} >= 0", default=0.0)


class PlanJson(BaseModel):
    """A whole plan.json (see :meth:`planner.result.PlanResult.to_dict`)."""

    model_config = ConfigDict(extra="forbid")
    format: StrictStr = _d(f"must be {PLAN_FORMAT!r}")
    version: StrictInt = _d(f"must be {PLAN_VERSION}")
    scenario: StrictStr = _d("must be a string")
    algorithm: StrictStr = _d("must be a string", default="")
    success: StrictBool = _d("must be true or false")
    message: StrictStr = _d("must be a string", default="")
    best_sysid: Optional[StrictInt] = _d("must be one of the vehicles' sysids or null", default=None)
    min_separation_km: Optional[Finite] = _d(f"{_NUM} or null")
    min_separation_margin_km: Optional[Finite] = _d(f"{_NUM} or null", default=None)
    arrival_spread_s: Optional[Finite] = _d(f"{_NUM} or null", default=None)
    nit: Annotated[StrictInt, Field(ge=0, le=2**63 - 1)] = _d("must be an integer in 0..9223372036854775807",
                                                                default=0)
    seconds: NonNeg = _d(f"{_NUM} >= 0")
    seed: Optional[Annotated[StrictInt, Field(ge=0, le=2**63 - 1)]] = _d(
        "must be an integer in 0..9223372036854775807 or null", default=None)
    violations: list[StrictStr] = _d("must be a list of strings", default_factory=list)
    vehicles: Annotated[list[VehicleJson], Field(min_length=1)] = _d("must be a non-empty list of vehicles")
    history: dict[Annotated[str, Field(pattern=r"^[0-9]+$")], list[Finite]] = _d(
        "must be an object {sysid: [route cost km, ...]}", default_factory=dict)
    scenario_path: Optional[StrictStr] = _d("must be a string (a scenario .toml)", default=None)
    schedule_tolerance_s: NonNeg = _d(f"{_NUM} >= 0", default=0.0)
    tolerated_slip_s: Optional[NonNeg] = _d(f"{_NUM} >= 0 or null", default=None)
    pair_slips: list[PairSlipJson] = _d("must be a list of pairs", default_factory=list)
    mission_time_s: Optional[NonNeg] = _d(f"{_NUM} >= 0 or null", default=None)
    mission_lower_bound_s: Optional[NonNeg] = _d(f"{_NUM} >= 0 or null", default=None)
    wind: WindJson = _d("must be an object {speed_m_s, from_deg, gust_m_s}", default_factory=WindJson)

    @model_validator(mode="before")
    @classmethod
    def _ours(cls, d):
        if not isinstance(d, dict):
            raise ValueError("must be a JSON object (a plan.json written by 'gcs plan')")
        if d.get("format") != PLAN_FORMAT or d.get("version") != PLAN_VERSION:
            raise ValueError(f"not a plan of this tool: 'format' must be {PLAN_FORMAT!r} and 'version' "
                             f"{PLAN_VERSION}, got {d.get('format')!r} and {d.get('version')!r}")
        return d

    @model_validator(mode="after")
    def _cross_keys(self):
        seen = set()
        for i, v in enumerate(self.vehicles):
            if v.sysid in seen:
                raise ValueError(f"vehicles[{i}]: 'sysid' {v.sysid} appears twice")
            seen.add(v.sysid)
        if self.best_sysid is not None and self.best_sysid not in seen:
            raise ValueError(f"'best_sysid' must be one of the vehicles' sysids or null, got {self.best_sysid!r}")
        return self


_MODELS = {"vehicles": VehicleJson, "pair_slips": PairSlipJson, "wind": WindJson}


def _message(source: str, err: ValidationError) -> str:
    """One line for the first error: the broken field's own rule (its description)."""
    errors = err.errors(include_url=False)
    # a misspelled key is both unknown and missing: naming the unknown one explains both
    e = next((x for x in errors if x.get("type") == "extra_forbidden"), errors[0])
    loc, kind = tuple(e.get("loc", ())), e.get("type", "")
    model, where, key, at_key = PlanJson, "", None, False
    for part in loc:  # walk the models: vehicles -> [i] -> field, wind -> field
        if isinstance(part, int) and key in _MODELS and model is PlanJson:
            model, where, key = _MODELS[key], f"{where}{key}[{part}]: ", None
        elif isinstance(part, str) and key == "wind" and model is PlanJson:
            model, where, key, at_key = WindJson, "wind: ", part, True
        elif isinstance(part, str) and key is None and model is not None:
            key, at_key = part, True
        else:
            at_key = False
    if kind in ("value_error", "assertion_error"):
        text = str(e.get("msg", "")).removeprefix("Value error, ")
        return f"{source}: {where}{text}"
    if key is None:
        return f"{source}: {where}{e.get('msg')}"
    if kind == "missing":
        return f"{source}: {where}missing key {key!r}"
    if kind == "extra_forbidden":
        return f"{source}: {where}unknown key {key!r}{nearest(key, model.model_fields)}"
    rule = model.model_fields[key].description or e.get("msg")
    got = f", got {e.get('input')!r}" if at_key else ""
    return f"{source}: {where}{key!r} {rule}{got}"


def validate_plan_json(d, source: str = "plan.json") -> PlanJson:
    """``d`` (parsed JSON) checked against :class:`PlanJson`; ValueError with one line otherwise."""
    try:
        return PlanJson.model_validate(d)
    except ValidationError as e:
        raise ValueError(" ".join(_message(source, e).split())[:400]) from None
