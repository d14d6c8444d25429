"""Shared pieces of the fuzz suite: hypothesis settings, JSON-document mutation, case counting.

Every fuzz test is deterministic (``derandomize=True``: the same examples on every run, so CI
cannot flake on a new one) and small (``max_examples`` per surface below); the counts each test
ran are kept in ``CASES`` and printed at the end of the session (``tests/fuzz/conftest.py``).
"""
from __future__ import annotations

import collections
import copy
import math
import os

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
GOLDEN = os.path.join(ROOT, "missions", "paper_scenario2")
SCENARIO = os.path.join(ROOT, "missions", "paper_scenario2.toml")

CASES: collections.Counter = collections.Counter()


def fuzz_settings(n: int):
    """``n`` examples, the same ones every run, no per-example deadline (a loaded 2-core box).

    ``FUZZ_SCALE=20`` runs twenty times as many, and ``FUZZ_RANDOM=1`` new random ones each run:
    a deeper search by hand, not for CI."""
    n = max(1, int(n * float(os.environ.get("FUZZ_SCALE", "1"))))
    return settings(max_examples=n, derandomize=not os.environ.get("FUZZ_RANDOM"), deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


def count(surface: str) -> None:
    CASES[surface] += 1


# JSON values of every kind, hostile ones included (NaN/inf are what json.load reads from NaN tokens)
json_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-2**70, max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from([1e40, -1e40, 91.0, -91.0, 181.0, 65536, -1, 0, 2**63, "", "1", "nan"]))
json_values = st.recursive(json_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=8)

# TOML-representable values (no null)
toml_scalars = st.one_of(
    st.booleans(), st.integers(min_value=-2**63, max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from([1e9, -1e9, 1e300, 0, -1, 0.0, 65536, "mmaco", "px4", "terrain"]))
toml_values = st.recursive(toml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)), max_leaves=6)


def paths(doc, prefix=()):
    """Every (path, value) inside a JSON-like document, containers included."""
    out = [(prefix, doc)]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths(v, prefix + (i,))
    return out


def set_at(doc, path, value):
    """A deep copy of ``doc`` with the value at ``path`` replaced (``path`` () replaces all)."""
    if not path:
        return value
    d = copy.deepcopy(doc)
    t = d
    for p in path[:-1]:
        t = t[p]
    t[path[-1]] = value
    return d


def delete_at(doc, path):
    d = copy.deepcopy(doc)
    t = d
    for p in path[:-1]:
        t = t[p]
    del t[path[-1]]
    return d


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def not_finite_number(v) -> bool:
    return isinstance(v, float) and not math.isfinite(v)


def one_line(text: str) -> bool:
    return len(text.strip().splitlines()) == 1
