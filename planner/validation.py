"""One-line messages from pydantic validation errors, shared by every input schema.

The schemas (``planner.plan_schema`` for ``plan.json``, ``gcs.mission.schema`` for QGroundControl
``.plan`` files and mission items) are pydantic models; a failed validation becomes one line
``"<file>: <key path>: <what>, got <value>"`` (the first error: one problem at a time, as the
hand-written checks before them reported), and an unknown key names the nearest valid one.
"""
from __future__ import annotations

import difflib
from collections.abc import Iterable

from pydantic import ValidationError

__all__ = ["ValidationError", "key_path", "nearest", "one_line"]


def nearest(key: str, valid: Iterable[str], *, listed: str = "valid keys", in_order: bool = False) -> str:
    """`` (did you mean 'x'?)`` for the closest valid key, or the list of valid keys (sorted, or
    ``in_order`` given: a scenario table's keys in their declaration order, after ``listed``)."""
    valid = list(valid) if in_order else sorted(valid)
    close = difflib.get_close_matches(str(key), valid, n=1, cutoff=0.6)
    if close:
        return f" (did you mean {close[0]!r}?)"
    return f" ({listed}: {', '.join(valid)})" if valid else ""


def key_path(loc: tuple) -> str:
    """``("mission", "items", 3, "params", 4)`` -> ``"mission.items[3].params[4]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif "[" in str(part) or str(part) in ("function-after", "function-before"):
            continue  # pydantic's union / validator branch tags, not keys
        else:
            out += ("." if out else "") + str(part)
    return out


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(source: str, err: ValidationError, fields_at=None) -> str:
    """The first error of ``err`` as ``"<source>: <key path>: <what>, got <value>"``.

    ``fields_at(loc)`` (optional) gives the valid keys of the object at ``loc`` so an unknown key
    names the nearest valid one.
    """
    errors = err.errors(include_url=False)
    # a misspelled key is both unknown and missing: naming the unknown one explains both
    e = next((x for x in errors if x.get("type") == "extra_forbidden"), errors[0])
    loc = tuple(e.get("loc", ()))
    where = key_path(loc)
    kind = e.get("type", "")
    msg = str(e.get("msg", "invalid")).removeprefix("Value error, ").removeprefix("Assertion failed, ")
    if kind == "missing":
        return f"{source}: {where}: missing (a required key)"
    if kind == "extra_forbidden":
        hint = nearest(loc[-1], fields_at(loc[:-1])) if fields_at else ""
        return f"{source}: {where}: unknown key{hint}"
    got = "" if kind in ("value_error", "assertion_error") else f", got {_short(e.get('input'))}"
    line = f"{source}: {where}: {msg[0].lower() + msg[1:] if msg else msg}{got}"
    return " ".join(line.split())
