"""The mission-file schemas (pydantic): QGroundControl ``.plan`` documents and mission items.

One place for the rules a mission item obeys whatever file it came from (:class:`ItemSchema`:
latitude in [-90, 90] deg, longitude in [-180, 180] deg as degE7 integers, a finite float32
altitude and params, a known MAV_FRAME and MAV_CMD, ``current``/``autocontinue`` 0 or 1, seq 0..n-1
and at most 65535 items, MAVLink's uint16 seq), and for the ``.plan`` JSON around them
(:class:`PlanFile`).  ``gcs.mission.waypoints.read_plan`` validates a document with
:func:`validate_plan_doc`; ``gcs.app.missions.load_missions`` checks every mission read, ``.waypoints``
or ``.plan``, with :func:`check_mission` before anything is sent.  Errors are
:class:`~gcs.mission.waypoints.WaypointsFileError`-shaped one-liners ``"<file>: <key>: <what>"``.

pydantic, not hand-written checks: the schema is stated once as types with ranges, errors come
as structured (location, kind, value) records that map onto our one-line messages, strict mode
refuses ``true`` or ``"5"`` where a number belongs, and ``allow_inf_nan=False`` refuses NaN/inf.
"""
from __future__ import annotations

import math
import os
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import (AfterValidator, BaseModel, ConfigDict, Field, StrictBool, StrictInt, ValidationError,
                      model_validator)

from .items import Mission
from ..dialect import MAV
from .encoding import KNOWN_FRAMES, known_command


class WaypointsFileError(ValueError):
    """A mission file that cannot be read; ``str(e)`` is ``"<path>:<line>: <what>"`` (one line)."""

    def __init__(self, path, line: int | None, what: str):
        self.path = os.fspath(path)
        self.line = line
        self.what = what
        super().__init__(f"{self.path}:{line}: {what}" if line is not None else f"{self.path}: {what}")


def _one_line(where: str, e: ValidationError) -> str:
    """planner.validation's one-line message of a validation error (imported on the error path
    only: importing planner runs planner/__init__, which loads scipy, 0.6 s of start-up that
    reading a good mission file does not need)."""
    from planner.validation import one_line  # deferred: see above (scipy through planner/__init__)

    return one_line(where, e)


MAX_ITEMS = 65535  # MISSION_COUNT.count and MISSION_ITEM_INT.seq are uint16
F32_MAX = float(np.finfo(np.float32).max)


def has_location(command: int) -> bool:
    """Whether MAVLink says ``command``'s params 5-7 are a position (``hasLocation`` of its
    MAV_CMD entry in pymavlink's common dialect; ArduPilot's own commands have none)."""
    e = MAV.enums["MAV_CMD"].get(command)
    return bool(getattr(e, "has_location", False))


def _known(is_known, what):
    def check(v: int) -> int:
        if not is_known(v):
            raise ValueError(f"unknown {what} {v} (not a {what})")
        return v
    return AfterValidator(check)


Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
def _f32(v: float) -> float:
    if not -F32_MAX <= v <= F32_MAX:
        raise ValueError(f"{v!r} does not fit a float32 (MISSION_ITEM_INT carries float32: |v| <= 3.4e38)")
    return v


Float32 = Annotated[float, Field(strict=True, allow_inf_nan=False), AfterValidator(_f32)]
Latitude = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-90.0, le=90.0)]
Longitude = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-180.0, le=180.0)]
Frame = Annotated[StrictInt, _known(KNOWN_FRAMES.__contains__, "MAV_FRAME")]
Command = Annotated[StrictInt, _known(known_command, "MAV_CMD")]


class ItemSchema(BaseModel):
    """One mission item (MISSION_ITEM_INT fields; ``x``/``y`` degE7, ``z`` m in ``frame``)."""

    model_config = ConfigDict(strict=True, extra="ignore")
    seq: Annotated[int, Field(ge=0, le=MAX_ITEMS - 1)]
    frame: Frame
    command: Command
    current: Literal[0, 1]
    autocontinue: Literal[0, 1]
    param1: float  # NaN allowed: QGroundControl writes an unset param as null
    param2: float
    param3: float
    param4: float
    x: Annotated[int, Field(ge=-900_000_000, le=900_000_000, description="latitude degE7")]
    y: Annotated[int, Field(ge=-1_800_000_000, le=1_800_000_000, description="longitude degE7")]
    z: Float32


def check_mission(mission: Mission, source: str) -> Mission:
    """``mission`` unchanged when every item obeys :class:`ItemSchema` and seq runs 0..n-1;
    else :class:`WaypointsFileError` naming ``source``, the item and the field."""
    if len(mission.items) > MAX_ITEMS:
        raise WaypointsFileError(source, None, f"{len(mission.items)} items; MAVLink missions hold at most "
                                 f"{MAX_ITEMS} (seq is uint16)")
    for k, it in enumerate(mission.items):
        try:
            ItemSchema.model_validate({f: getattr(it, f) for f in ItemSchema.model_fields})
        except ValidationError as e:
            names = {"x": "latitude (x, degE7)", "y": "longitude (y, degE7)", "z": "altitude (z, m)"}
            field = str(e.errors()[0]["loc"][0])
            text = _one_line(f"item {k}", e).replace(f"item {k}: {field}:", f"item {k}: {names.get(field, field)}:", 1)
            raise WaypointsFileError(source, None, text) from None
        if it.seq != k:
            raise WaypointsFileError(source, None, f"item {k}: seq {it.seq} out of order (expected {k})")
    return mission


# ------------------------------------------------------------------------------ .plan (QGC JSON)

Param = Optional[Float32]  # null: unset


class PlanItem(BaseModel):
    """A ``SimpleItem`` of a ``.plan`` (QGroundControl writes more keys: they are ignored)."""

    model_config = ConfigDict(extra="ignore")
    type: Literal["SimpleItem"]
    command: Command
    frame: Frame
    params: tuple[Param, Param, Param, Param, Optional[Finite], Optional[Finite], Param]
    autoContinue: StrictBool

    @model_validator(mode="before")
    @classmethod
    def _simple(cls, d):
        kind = d.get("type") if isinstance(d, dict) else d
        if kind != "SimpleItem":
            raise ValueError(f"only SimpleItem is supported, got {kind!r}")
        return d

    @model_validator(mode="after")
    def _position(self):
        # a located command (MAVLink's hasLocation) or a global frame: params 5-7 are a position;
        # else plain params (null: unset)
        positional = self.frame != MAV.MAV_FRAME_MISSION or has_location(self.command)
        lat, lon, alt = self.params[4], self.params[5], self.params[6]
        for name, v, lim in (("latitude (params[4])", lat, 90.0), ("longitude (params[5])", lon, 180.0)):
            if (v is None and positional) or (v is not None and not -lim <= v <= lim):
                raise ValueError(f"{name} must be a number in [-{lim:g}, {lim:g}] deg, got {v!r}")
        if alt is None and positional:
            raise ValueError("altitude (params[6]) must be a number, got None")
        return self


class PlanMission(BaseModel):
    model_config = ConfigDict(extra="ignore")
    version: Literal[2]
    plannedHomePosition: tuple[Latitude, Longitude, Float32]
    items: Annotated[list[PlanItem], Field(max_length=MAX_ITEMS - 1)]
    firmwareType: Optional[StrictInt] = None


class PlanFile(BaseModel):
    """A QGroundControl ``.plan`` document (``fileType`` "Plan", ``version`` 1, ``mission`` v2)."""

    model_config = ConfigDict(extra="ignore")
    fileType: Literal["Plan"]
    version: Literal[1]
    mission: PlanMission


def validate_plan_doc(doc, source: str) -> PlanFile:
    """The parsed JSON of a ``.plan`` checked against :class:`PlanFile`; a bad one raises
    :class:`WaypointsFileError` ``"<file>: <key path>: <what>, got <value>"``."""
    if not isinstance(doc, dict):
        raise WaypointsFileError(source, None, 'must be a JSON object with fileType "Plan"')
    try:
        return PlanFile.model_validate(doc)
    except ValidationError as e:
        raise WaypointsFileError(source, None, _one_line("", e).removeprefix(": ")) from None


def finite_or_nan(v) -> float:
    """A ``.plan`` param: null reads as NaN."""
    return math.nan if v is None else float(v)
