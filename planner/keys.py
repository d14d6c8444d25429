"""The vocabulary the scenario's tables are declared in (pydantic): key types, ranges that name
another key, cross-key rules, defaults taken from another key, and the reading of a declaration.

A table is a frozen dataclass (a :class:`Table`) whose fields are its keys; each field's
annotation says its type, its range and its rules, its dataclass default is the key's default, and
``key("...")`` says what it means. ``pydantic.TypeAdapter(cls)`` validates a table against that declaration and builds
the dataclass; :func:`specs` reads the same declaration for the loader's one-line messages
(``planner.scenario.messages``) and for the key tables of docs/scenario.md (``docs/gen_cli.py``).
Rules see the table's keys validated so far (``info.data``) and what the loader knows
(``info.context``: the airspace, the terrain), as a :class:`Known`.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Callable
from typing import Annotated, Any, Literal

import annotated_types as at
from pydantic import BeforeValidator, ConfigDict, Field, ValidationInfo, model_validator
from pydantic.fields import FieldInfo
from pydantic_core import core_schema

Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A TOML integer or float, finite (``nan`` and ``inf`` are refused), never ``true`` / ``false``."""
Integer = Annotated[int, Field(strict=True)]
"""A TOML integer (``2.0`` is refused)."""
Text = Annotated[str, Field(strict=True)]


def key(description: str, **constraints) -> FieldInfo:
    """What a key means (shown in the docs' key table), with pydantic constraints (``ge=0``...)."""
    return Field(description=description, **constraints)


def default_of(cls, name: str):
    """The dataclass default of ``cls.name`` (a table that builds ``cls`` keeps its defaults)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return f.default if f.default_factory is dataclasses.MISSING else f.default_factory()


@dataclasses.dataclass(frozen=True)
class Components:
    """The parts of a vector key, e.g. ``("x", "y", "z")``: its type reads ``[x, y, z]``."""

    names: tuple[str, ...]


def _a_list(value):
    if not isinstance(value, list):
        raise ValueError("not a list")  # any error of a vector is reported as "a list of n finite numbers"
    return value


def Vec(*names: str):
    """A list of ``len(names)`` finite numbers, read as a tuple of floats."""
    return Annotated[tuple[(Number,) * len(names)], BeforeValidator(_a_list), Components(names)]


@dataclasses.dataclass(frozen=True)
class Of:
    """The table class(es) of a key holding a table or an array of tables (several: the kinds of
    ``[terrain]``); the loader checks each table against its class when it comes to it."""

    classes: tuple[type, ...]

    def __init__(self, *classes: type):
        object.__setattr__(self, "classes", classes)


class Unknown(LookupError):
    """A rule needs a key that is not known here (invalid itself, or not given to the loader)."""


class Known:
    """What a rule may look at: the table's keys validated so far, then the loader's context."""

    def __init__(self, data=None, context=None):
        self.data, self.context = data or {}, context or {}

    def __getitem__(self, name: str):
        if name in self.data:
            return self.data[name]
        if name in self.context:
            return self.context[name]
        raise Unknown(name)


class Broken(ValueError):
    """A broken rule: ``message`` follows the key's name (``"= 3 is ..."`` or ``"is ..."``);
    ``key`` names the key it is reported under when that is not the key that carries the rule."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.message, self.key = message, key


class Rule:
    """A check of a key that needs more than its value: ``check(value, known)`` returns the
    message of the broken rule or None; ``doc`` is what the docs' "valid" column says of it. A rule
    runs after the key's own type and range, in the table's key order, so it sees the keys before it;
    ``key`` reports it under another key (the rule joining three speeds sits on the last of them).
    pydantic does not validate a default: a rule that must hold for it too needs
    ``key(..., validate_default=True)``."""

    def __init__(self, doc: str, check: Callable[[Any, Known], str | None], *, key: str | None = None):
        self.doc, self.check, self.key = doc, check, key

    def __get_pydantic_core_schema__(self, source, handler):
        return core_schema.with_info_after_validator_function(self._validate, handler(source))

    def _validate(self, value, info: ValidationInfo):
        try:
            message = self.check(value, Known(info.data, info.context))
        except Unknown:  # what it joins is invalid (its own error comes first) or not known here
            return value
        if message:
            raise Broken(message, self.key)
        return value


def interval(lo, hi, lo_open: bool = False, hi_open: bool = False) -> str:
    """``[0, 2.0)``; a missing end is ``-inf`` / ``inf``, open (infinity is no number a key takes)."""
    a, b = "(" if lo_open or lo is None else "[", ")" if hi_open or hi is None else "]"
    return f"{a}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{b}"


class Bound(Rule):
    """A range whose ends may name another key or a value the loader knows:
    ``Bound(0, "z_max_km", hi_open=True)`` is ``[0, z_max_km)``; ``within="x_km"`` is the
    closed range of a ``[min, max]`` the loader knows."""

    def __init__(self, lo=None, hi=None, *, lo_open=False, hi_open=False, within: str | None = None):
        self.lo, self.hi, self.lo_open, self.hi_open, self.within = lo, hi, lo_open, hi_open, within
        doc = f"within the airspace's `{within}`" if within else interval(lo, hi, lo_open, hi_open)
        super().__init__(doc, self._check)

    def ends(self, known: Known) -> tuple:
        """(lo, hi) with the names resolved; a name not known stays a name."""
        if self.within:
            try:
                return tuple(known[self.within])
            except Unknown:
                return f"{self.within}[0]", f"{self.within}[1]"

        def value(end):
            if isinstance(end, str):
                try:
                    return known[end]
                except Unknown:
                    return end
            return end

        return value(self.lo), value(self.hi)

    def text(self, known: Known) -> str:
        return interval(*self.ends(known), self.lo_open, self.hi_open)

    def _check(self, value, known: Known):
        lo, hi = self.ends(known)
        below = isinstance(lo, (int, float)) and (value < lo or (self.lo_open and value == lo))
        above = isinstance(hi, (int, float)) and (value > hi or (self.hi_open and value == hi))
        if below or above:
            return f"= {value!r} is out of range (valid: {interval(lo, hi, self.lo_open, self.hi_open)})"
        return None


@dataclasses.dataclass(frozen=True)
class DefaultFrom:
    """A key left out takes the value of ``name`` (another key, or a value the loader knows);
    ``smaller``: the smaller of that and the key's own default. ``doc`` is how the docs say it."""

    name: str
    smaller: bool = False
    doc: str | None = None


def fill_defaults(cls, data, context=None):
    """``data`` with each key left out that has a :class:`DefaultFrom` filled in (a pydantic
    ``before`` model validator calls this); a source that is not a finite number is left to its
    own error."""
    if not isinstance(data, dict):
        return data
    out = dict(data)
    given = {s.name: s.default for s in specs(cls).values() if not s.required} | data  # the keys' defaults too
    for spec in specs(cls).values():
        d = spec.derived
        if d is None or spec.name in out:
            continue
        try:
            v = Known(given, context)[d.name]
        except Unknown:
            continue
        if d.smaller:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                continue
            v = min(v, spec.default)
        out[spec.name] = v
    return out


class Table:
    """The base of a declared table (a frozen dataclass): an unknown key is refused (a misspelled
    key is an error, never silently ignored) and a key left out that has a :class:`DefaultFrom`
    is filled in before pydantic validates the rest."""

    __pydantic_config__ = ConfigDict(extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _derived_defaults(cls, data, info: ValidationInfo):
        return fill_defaults(cls, data, info.context)


@dataclasses.dataclass(frozen=True)
class Spec:
    """One key as declared: what :func:`specs` reads from a table's field."""

    name: str
    kind: str  # "number", "integer", "string", "vector", "table" or "tables" (an array of tables)
    required: bool
    default: Any
    description: str = ""
    choices: tuple = ()
    components: tuple[str, ...] = ()
    item: type | None = None  # the table class of an array of tables (None: any table)
    lo: Any = None  # a number, or the name of a key or of a value the loader knows (a Bound's)
    hi: Any = None
    lo_open: bool = False
    hi_open: bool = False
    min_items: int = 0
    of: tuple[type, ...] = ()  # the class(es) of a table or of an array's tables, if declared
    bound: Bound | None = None
    rules: tuple[Rule, ...] = ()
    derived: DefaultFrom | None = None

    def range_text(self, known: Known | None = None) -> str:
        """The valid range, names resolved from ``known`` where it can; "" when unbounded."""
        if self.bound is not None:
            return self.bound.text(known or Known())
        if self.lo is None and self.hi is None:
            return ""
        return interval(self.lo, self.hi, self.lo_open, self.hi_open)


_KINDS = {float: "number", int: "integer", str: "string", dict: "table"}


def _read(name: str, hint, f: dataclasses.Field) -> Spec:
    meta: list = []
    if typing.get_origin(hint) is Annotated:
        hint, *meta = typing.get_args(hint)
    flat, description = [], ""
    for m in meta:
        if isinstance(m, FieldInfo):
            flat += m.metadata
            description = m.description or description
        else:
            flat.append(m)
    kw: dict[str, Any] = {}
    origin = typing.get_origin(hint)
    if origin is Literal:
        kw.update(kind="string", choices=typing.get_args(hint))
    elif origin is tuple:
        kw.update(kind="vector", components=next(m.names for m in flat if isinstance(m, Components)))
    elif origin is list:
        item = typing.get_args(hint)[0]
        kw.update(kind="tables", item=None if item in (dict, Any) else item)
    else:
        kw.update(kind=_KINDS[hint])
    for m in flat:
        if isinstance(m, at.Ge | at.Gt):
            kw.update(lo=getattr(m, "ge", getattr(m, "gt", None)), lo_open=isinstance(m, at.Gt))
        elif isinstance(m, at.Le | at.Lt):
            kw.update(hi=getattr(m, "le", getattr(m, "lt", None)), hi_open=isinstance(m, at.Lt))
        elif isinstance(m, at.MinLen):
            kw.update(min_items=m.min_length)
        elif isinstance(m, DefaultFrom):
            kw.update(derived=m)
        elif isinstance(m, Of):
            kw.update(of=m.classes)
    if kw.get("item") is not None:
        kw.setdefault("of", (kw["item"],))
    kw["bound"] = bound = next((m for m in flat if isinstance(m, Bound)), None)
    if bound is not None and not bound.within:  # its ends, names included
        kw.update(lo=bound.lo, hi=bound.hi, lo_open=bound.lo_open, hi_open=bound.hi_open)
    kw["rules"] = tuple(m for m in flat if isinstance(m, Rule))
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        default = dataclasses.MISSING
    return Spec(name, required=default is dataclasses.MISSING and kw.get("derived") is None,
                default=None if default is dataclasses.MISSING else default, description=description, **kw)


@functools.cache
def specs(cls) -> dict[str, Spec]:
    """Every key of the table ``cls`` (a dataclass), in declaration order."""
    hints = typing.get_type_hints(cls, include_extras=True)
    return {f.name: _read(f.name, hints[f.name], f) for f in dataclasses.fields(cls)}


def rules_under(cls, name: str) -> list[Rule]:
    """The rules reported under key ``name`` of ``cls``, wherever they are declared (ranges not included)."""
    return [r for s in specs(cls).values() for r in s.rules
            if not isinstance(r, Bound) and (r.key or s.name) == name]
