"""Fuzz the input files through the loaders every entry point uses: the scenario (TOML and its
parsed form), ``.waypoints`` and ``.plan`` mission files (``gcs.app.missions.load_missions``, the
upload path) and ``plan.json`` (``gcs.app.inputs.load_plan``).

Properties: a file is either read or refused with the input error of its kind (one line naming
the file), never another exception; a file broken on purpose (a latitude of 91, an unknown key,
NaN where a number belongs, ...) is refused, never read.
"""
from __future__ import annotations

import copy
import json
import math
import os
import tomllib

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from tests.support.fuzz_helpers import (GOLDEN, SCENARIO, count, delete_at, fuzz_settings, is_number, json_values, one_line,
                          paths, set_at, toml_values)
from gcs.mission.waypoints import WaypointsFileError
from gcs.app.errors import InputError
from gcs.app.inputs import load_plan
from gcs.app.missions import load_missions
from planner import ScenarioError, load_scenario, scenario_from_dict
from planner.scenario import table_keys

with open(SCENARIO, "rb") as _f:
    SCENARIO_DOC = tomllib.load(_f)
with open(SCENARIO, "rb") as _f:
    SCENARIO_BYTES = _f.read()
with open(os.path.join(GOLDEN, "uav1.waypoints"), "rb") as _f:
    WAYPOINTS = _f.read()
with open(os.path.join(GOLDEN, "uav1.plan")) as _f:
    QGC_PLAN = json.load(_f)
with open(os.path.join(GOLDEN, "plan.json")) as _f:
    PLAN_JSON = json.load(_f)

HOSTILE_BYTES = st.one_of(st.binary(max_size=300), st.sampled_from([b"", b"\xff\xfe\x00", b"\x00" * 64]))


def _truncated_or_spliced(base: bytes):
    return st.one_of(
        st.integers(0, len(base)).map(lambda n: base[:n]),
        st.tuples(st.integers(0, len(base)), HOSTILE_BYTES).map(lambda t: base[:t[0]] + t[1] + base[t[0]:]),
        HOSTILE_BYTES)


# ------------------------------------------------------------------------------------ scenario

def _scenario_refused(doc, source="fuzz.toml") -> str | None:
    """None when the scenario loads, else its one-line error (anything else fails the test)."""
    try:
        scenario_from_dict(doc, source=source)
        return None
    except ScenarioError as e:
        assert one_line(str(e)) and source in str(e)
        return str(e)


@fuzz_settings(60)
@given(data=st.data())
def test_fuzz_scenario_any_value_anywhere(data):
    """Any TOML value at any key (or a key removed, or a new key): read or one ScenarioError."""
    where = data.draw(st.sampled_from(paths(SCENARIO_DOC)[1:]), label="path")
    path, _ = where
    op = data.draw(st.sampled_from(["set", "delete", "add"]), label="op")
    if op == "set":
        doc = set_at(SCENARIO_DOC, path, data.draw(toml_values, label="value"))
    elif op == "delete":
        doc = delete_at(SCENARIO_DOC, path)
    else:
        parent = path[:-1]
        target = dict(paths(SCENARIO_DOC))[parent]
        assume(isinstance(target, dict))
        doc = set_at(SCENARIO_DOC, parent + (data.draw(st.text(min_size=1, max_size=10), label="key"),),
                     data.draw(toml_values, label="value"))
    count("scenario")
    _scenario_refused(doc)


NUMERIC = [(p, v) for p, v in paths(SCENARIO_DOC) if is_number(v)]
TABLES = [(p, v) for p, v in paths(SCENARIO_DOC) if isinstance(v, dict)]


@fuzz_settings(40)
@given(where=st.sampled_from(NUMERIC),
       bad=st.sampled_from([math.nan, math.inf, -math.inf, "12", True, [1.0], {"a": 1}]))
def test_fuzz_scenario_non_number_is_refused(where, bad):
    """A number of the scenario replaced by NaN, inf, a string, a bool, a list or a table: refused
    with the key named."""
    count("scenario")
    path, _ = where
    err = _scenario_refused(set_at(SCENARIO_DOC, path, bad))
    assert err is not None, f"{path} = {bad!r} was accepted"
    assert str(next(p for p in reversed(path) if isinstance(p, str))) in err


@fuzz_settings(30)
@given(where=st.sampled_from(TABLES), suffix=st.text(alphabet="qzjQ_", min_size=1, max_size=4))
def test_fuzz_scenario_unknown_key_is_refused(where, suffix):
    """A misspelled key (an existing one with letters no real key ends in) in any table: refused,
    naming the key (never silently ignored: ``[[no_flyx]]``, ``clearence_km``)."""
    count("scenario")
    path, table = where
    assume(table)
    key = sorted(table)[len(suffix) % len(table)] + "_" + suffix
    err = _scenario_refused(set_at(SCENARIO_DOC, path + (key,), 1.0))
    assert err is not None and repr(key) in err


@fuzz_settings(40)
@given(raw=_truncated_or_spliced(SCENARIO_BYTES))
def test_fuzz_scenario_file_bytes(tmp_path_factory, raw):
    """Truncated, spliced or random bytes as the scenario file: read or one ScenarioError."""
    count("scenario")
    p = tmp_path_factory.mktemp("sc") / "fuzz.toml"
    p.write_bytes(raw)
    try:
        load_scenario(p)
    except ScenarioError as e:
        assert one_line(str(e)) and str(p) in str(e)


# ------------------------------------------------------------------------------------ .waypoints

def _load_one(path) -> str | None:
    """None when ``load_missions`` (the upload path) reads the file, else its one-line error."""
    try:
        load_missions([str(path)])
        return None
    except (WaypointsFileError, InputError) as e:
        assert one_line(str(e)) and str(path) in str(e), str(e)
        return str(e)


@fuzz_settings(60)
@given(raw=_truncated_or_spliced(WAYPOINTS))
def test_fuzz_waypoints_bytes(tmp_path_factory, raw):
    count("waypoints")
    p = tmp_path_factory.mktemp("wp") / "uav1.waypoints"
    p.write_bytes(raw)
    _load_one(p)


WP_LINES = WAYPOINTS.decode().splitlines()


@fuzz_settings(60)
@given(line=st.integers(1, len(WP_LINES) - 1), col=st.integers(0, 11),
       token=st.one_of(st.text(alphabet="0123456789.-+eEnaif", min_size=1, max_size=12),
                       st.sampled_from(["nan", "inf", "-inf", "1e40", "91", "-90.0000001", "181", "65536", "2",
                                        "-1", "1e400", "0x10", "1_0"])))
def test_fuzz_waypoints_field(tmp_path_factory, line, col, token):
    """One field of one line replaced by a numeric-looking token: read or refused naming the line;
    a latitude outside [-90, 90], a longitude outside [-180, 180] or a non-finite number refused."""
    count("waypoints")
    fields = WP_LINES[line].split("\t")
    fields[col] = token
    lines = list(WP_LINES)
    lines[line] = "\t".join(fields)
    p = tmp_path_factory.mktemp("wp") / "uav1.waypoints"
    p.write_text("\n".join(lines) + "\n")
    err = _load_one(p)
    try:
        v = float(token)
    except ValueError:
        v = None
    if v is not None and (not math.isfinite(v) or (col == 8 and abs(v) > 90) or (col == 9 and abs(v) > 180)
                          or (col == 10 and abs(v) > 3.4e38)):
        assert err is not None, f"line {line + 1} column {col} = {token!r} was accepted"
        assert f":{line + 1}:" in err


def test_fuzz_waypoints_too_many_items(tmp_path):
    """100 000 items (MAVLink's seq is uint16): refused as bad input, not an internal error."""
    count("waypoints")
    body = WP_LINES[1].split("\t")
    lines = [WP_LINES[0]] + ["\t".join([str(k)] + body[1:]) for k in range(100_000)]
    p = tmp_path / "uav1.waypoints"
    p.write_text("\n".join(lines) + "\n")
    err = _load_one(p)
    assert err is not None and "65535" in err


# ------------------------------------------------------------------------------------ .plan

QGC_ITEMS = QGC_PLAN["mission"]["items"]
POSITIONAL = [k for k, d in enumerate(QGC_ITEMS) if d["frame"] != 2]


def _write_json(tmp_path_factory, name, doc) -> str:
    p = tmp_path_factory.mktemp("js") / name
    p.write_text(json.dumps(doc))  # NaN / Infinity tokens as Python's json writes them
    return str(p)


@fuzz_settings(80)
@given(data=st.data())
def test_fuzz_qgc_plan_any_value_anywhere(tmp_path_factory, data):
    count("qgc_plan")
    path, _ = data.draw(st.sampled_from(paths(QGC_PLAN)), label="path")
    doc = set_at(QGC_PLAN, path, data.draw(json_values, label="value"))
    _load_one(_write_json(tmp_path_factory, "uav1.plan", doc))


@fuzz_settings(40)
@given(k=st.sampled_from(POSITIONAL), bad=st.sampled_from([
    (4, 91.0), (4, -90.5), (5, 181.0), (5, -180.01), (4, None), (5, None), (6, None), (6, 1e40), (6, math.nan),
    (4, math.inf), (4, "0"), (0, 1e39), (4, True)]))
def test_fuzz_qgc_plan_bad_position_is_refused(tmp_path_factory, k, bad):
    """The issue's cases: latitude 91, longitude 181, latitude null, altitude 1e40 (and kin) in a
    positional item of a .plan are refused naming the item, never uploaded."""
    count("qgc_plan")
    col, value = bad
    doc = set_at(QGC_PLAN, ("mission", "items", k, "params", col), value)
    err = _load_one(_write_json(tmp_path_factory, "uav1.plan", doc))
    assert err is not None, f"items[{k}].params[{col}] = {value!r} was accepted"
    assert f"mission.items[{k}]" in err


@fuzz_settings(20)
@given(bad=st.sampled_from([(0, 90.5), (1, 200.0), (2, 1e40), (0, None), (1, "x"), (2, math.nan)]))
def test_fuzz_qgc_plan_bad_home_is_refused(tmp_path_factory, bad):
    count("qgc_plan")
    doc = set_at(QGC_PLAN, ("mission", "plannedHomePosition", bad[0]), bad[1])
    err = _load_one(_write_json(tmp_path_factory, "uav1.plan", doc))
    assert err is not None and "plannedHomePosition" in err


@fuzz_settings(30)
@given(raw=_truncated_or_spliced(json.dumps(QGC_PLAN).encode()))
def test_fuzz_qgc_plan_bytes(tmp_path_factory, raw):
    count("qgc_plan")
    p = tmp_path_factory.mktemp("pl") / "uav1.plan"
    p.write_bytes(raw)
    _load_one(p)


# ------------------------------------------------------------------------------------ plan.json

def _plan_refused(tmp_path_factory, doc) -> str | None:
    p = _write_json(tmp_path_factory, "plan.json", doc)
    try:
        load_plan(p)
        return None
    except InputError as e:
        assert one_line(str(e)) and p in str(e), str(e)
        return str(e)


@fuzz_settings(80)
@given(data=st.data())
def test_fuzz_plan_json_any_value_anywhere(tmp_path_factory, data):
    count("plan_json")
    path, _ = data.draw(st.sampled_from(paths(PLAN_JSON)), label="path")
    _plan_refused(tmp_path_factory, set_at(PLAN_JSON, path, data.draw(json_values, label="value")))


PLAN_NUMBERS = [(p, v) for p, v in paths(PLAN_JSON) if is_number(v)]


@fuzz_settings(40)
@given(where=st.sampled_from(PLAN_NUMBERS), bad=st.sampled_from([math.nan, math.inf, "1", True, [1], {}]))
def test_fuzz_plan_json_non_number_is_refused(tmp_path_factory, where, bad):
    count("plan_json")
    assert _plan_refused(tmp_path_factory, set_at(PLAN_JSON, where[0], bad)) is not None, where


@fuzz_settings(20)
@given(where=st.sampled_from([(), ("vehicles", 0)]), key=st.text(alphabet="abcxyz_", min_size=1, max_size=8))
def test_fuzz_plan_json_unknown_key_is_refused(tmp_path_factory, where, key):
    count("plan_json")
    table = dict(paths(PLAN_JSON))[where]
    assume(key not in table and key != "scenario_path" and key not in ("start_delay_s", "hold_vertex",
                                                                       "colony_cost"))
    err = _plan_refused(tmp_path_factory, set_at(PLAN_JSON, where + (key,), 1))
    assert err is not None and repr(key) in err


@fuzz_settings(30)
@given(raw=_truncated_or_spliced(json.dumps(PLAN_JSON).encode()))
def test_fuzz_plan_json_bytes(tmp_path_factory, raw):
    count("plan_json")
    p = tmp_path_factory.mktemp("pj") / "plan.json"
    p.write_bytes(raw)
    try:
        load_plan(p)
    except InputError as e:
        assert one_line(str(e)) and str(p) in str(e)


@pytest.mark.parametrize("spoil", ["duplicate", "success_string", "success_missing", "history_list",
                                   "scenario_number"])
def test_fuzz_plan_json_issue_cases(tmp_path_factory, spoil):
    """The issue's plan.json cases are refused (they were exported, or exit 4)."""
    count("plan_json")
    d = json.loads(json.dumps(PLAN_JSON))
    if spoil == "duplicate":
        d["vehicles"].append(d["vehicles"][0])
    elif spoil == "success_string":
        d["success"] = "true"
    elif spoil == "success_missing":
        del d["success"]
    elif spoil == "history_list":
        d["history"] = []
    else:
        d["scenario_path"] = 7
    assert _plan_refused(tmp_path_factory, d) is not None


def _known_keys():
    """(table, key) for every key the scenario reader accepts, from its own declaration."""
    arrays = {"vehicle", "no_fly", "threat"}
    out = []
    for t, names in table_keys().items():
        if t != "peaks":
            out += [("" if t == "top" else f"[{t}]" if t in arrays else t, k) for k in names
                    if (t, k) != ("top", "name")]
    return out


@pytest.mark.parametrize("table, key", _known_keys())
def test_fuzz_scenario_every_accepted_key_is_read(table, key):
    """Every key the reader accepts is also checked: a table where a number or string belongs is
    refused naming the key (found: [terrain] file / cell_km / units / reference / origin_km were
    accepted and ignored with kind = "peaks")."""
    count("scenario")
    doc = copy.deepcopy(SCENARIO_DOC)
    junk = {"junk": 1}
    if table.startswith("["):
        arr = table.strip("[]")
        doc.setdefault(arr, [{}])
        doc[arr] = doc[arr] or [{}]
        doc[arr][0][key] = junk
    elif table:
        doc.setdefault(table, {})[key] = junk
    else:
        doc[key] = junk
    err = _scenario_refused(doc)
    assert err is not None, f"{table} {key} = {{junk = 1}} was accepted"
    assert key in err or table.strip("[]") in err, err


@pytest.mark.parametrize("table, key", [("constraints", "max_segment_km"), ("[vehicle]", "max_climb_m_s"),
                                        ("[vehicle]", "max_descent_m_s"), ("[vehicle]", "max_bank_deg")])
def test_fuzz_scenario_tiny_positive_is_refused(table, key):
    """Found by probing the open ranges: 1e-300 in these keys made planning run without end
    (max_segment_km), raise OverflowError (climb / descent) or a 1e300 m turn radius (bank)."""
    count("scenario")
    doc = copy.deepcopy(SCENARIO_DOC)
    if table.startswith("["):
        for v in doc["vehicle"]:
            v[key] = 1e-300
    else:
        doc[table][key] = 1e-300
    err = _scenario_refused(doc)
    assert err is not None and f"{key} = 1e-300 is out of range" in err
