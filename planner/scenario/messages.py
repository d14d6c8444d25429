"""A scenario file's one-line errors, made from pydantic's validation errors and the declaration
of the table (``planner.keys.specs``): the key with its table path, what is wrong, the valid
range or choices, the nearest known key for a typo (difflib).

``[algorithm] rho = 1.5 is out of range (valid: (0, 1])``, ``[[vehicle]] sysid 2 type: must be
one of 'plane', 'copter', got 'heli'``, ``unknown key 'grid_kmm' in [algorithm] (did you mean
'grid_km'?)``. The first error is reported (one problem at a time), an unknown key before any
other: a misspelled key is both unknown and missing, and naming the unknown one explains both.
"""
from __future__ import annotations

from collections.abc import Callable

from ..keys import Broken, Known, Spec, specs
from ..validation import nearest

_UNKNOWN = ("unexpected_keyword_argument", "extra_forbidden")
_RANGE = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


class ScenarioError(ValueError):
    """A scenario file that cannot be planned; the message is one line naming file and key."""


Label = str | Callable[[str | None], str]  # a table's name in messages, or one per key ([[vehicle]])


def unknown_key(key, valid, where: str) -> str:
    return f"unknown key {key!r} in {where or 'the top level'}{nearest(key, valid, listed='valid', in_order=True)}"


def join(name: str, message: str) -> str:
    """``name: message``, or ``name = ...`` when the message is the rest of an equation."""
    return f"{name}{' ' if message.startswith('= ') else ': '}{message}"


def is_unknown_key(error: dict) -> bool:
    return error["type"] in _UNKNOWN


def error_line(cls, errors: list[dict], label: Label, data, context=None, *, taken_elsewhere=()) -> str:
    """The first of pydantic's ``errors`` of validating ``data`` as table ``cls`` (an unknown key
    before any other) as one line without the file name. ``taken_elsewhere``: keys another kind of
    this table takes (``[terrain]``), refused as unused with this kind rather than unknown."""
    e = next((x for x in errors if is_unknown_key(x)), errors[0])
    loc = list(e["loc"])
    name_of = label if callable(label) else (lambda key, lab=label: lab)
    while True:  # down through arrays of tables: [terrain] peaks #2 x_km
        k = loc.pop(0) if loc else None
        spec = specs(cls).get(k) if isinstance(k, str) else None
        if spec is None or spec.kind != "tables" or not loc or not isinstance(loc[0], int):
            break
        i = loc.pop(0)
        where = f"{name_of(k)} {k} #{i + 1}" if name_of(k) else f"[[{k}]] #{i + 1}"
        if not loc or spec.item is None:
            return f"{where}: must be a table" + _listing(spec)
        cls, data, name_of, taken_elsewhere = spec.item, data[k][i], (lambda key, w=where: w), ()
    if spec is None:
        if k in taken_elsewhere:
            return f"{name_of(k)} {k}: is not used with {cls.used_with} (it takes {', '.join(specs(cls))})"
        return unknown_key(k, taken_elsewhere or tuple(specs(cls)), name_of(None))
    broken = e.get("ctx", {}).get("error") if e["type"] == "value_error" else None
    if isinstance(broken, Broken):  # a rule, reported under the key it names
        k = broken.key or k
        return join(f"{name_of(k)} {k}" if name_of(k) else k, broken.message)
    where = f"{name_of(k)} {k}" if name_of(k) else (k if spec.kind not in ("table", "tables") else
                                                    f"[{k}]" if spec.kind == "table" else f"[[{k}]]")
    given = isinstance(data, dict) and k in data
    return join(where, _what(spec, e, data[k] if given else None, given, Known({}, context)))


def _listing(spec: Spec) -> str:
    """`` {x_km, y_km, ...}``: the keys of a nested table, in its messages."""
    return f" {{{', '.join(specs(spec.item))}}}" if spec.item else ""


def _what(spec: Spec, e: dict, raw, given: bool, known: Known) -> str:
    """What is wrong with key ``spec`` (the text after its name); ``raw``: its value, if ``given``."""
    kind, t, v = spec.kind, e["type"], e.get("input")
    if kind == "table":
        return "missing table" if t == "missing" else "must be a table"
    if kind == "tables":
        if spec.min_items:
            return f"missing: at least one [[{spec.name}]] table"
        if spec.item is not None:
            return f"missing: a list of{_listing(spec)} tables"
        return "must be an array of tables"
    if not given:
        if kind == "vector":
            return f"missing key (a list of {len(spec.components)} numbers)"
        if spec.choices:
            return f"missing key (one of {', '.join(repr(c) for c in spec.choices)})"
        rng = spec.range_text(known)
        return f"missing key (valid: {rng})" if rng else "missing key"
    if kind == "vector":
        return f"must be a list of {len(spec.components)} finite numbers, got {raw!r}"
    if kind == "string":
        if not isinstance(v, str):
            return f"must be a string, got {v!r}"
        return f"must be one of {', '.join(repr(c) for c in spec.choices)}, got {v!r}"
    if t in _RANGE:
        return f"= {float(v) if kind == 'number' else v!r} is out of range (valid: {spec.range_text(known)})"
    if kind == "integer":
        return f"must be an integer, got {v!r}"
    if t == "finite_number":
        return f"must be finite, got {float(v)!r}"
    return f"must be a number, got {v!r}"
