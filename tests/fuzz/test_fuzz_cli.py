"""Fuzz the ``gcs`` command line: numeric options, ``--sysid``, connection strings, signing keys,
and mutated files handed to ``export`` / ``upload`` (in-process ``main(argv)``), plus a small
sample through a real ``python -m gcs`` subprocess.

Properties: never exit 4 (internal error) nor a traceback; an invalid value is exit 2 with one
line naming the option, before anything is written (the ``--out`` folder stays absent); with
``--json`` stdout is one JSON document; a valid value is taken as given.  The oracles are the
documented ranges (docs/cli.md), written out here, not the parser's own type functions.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys

from hypothesis import given
from hypothesis import strategies as st

from tests.support.fuzz_helpers import GOLDEN, ROOT, SCENARIO, count, fuzz_settings, one_line, paths, set_at, json_values
from gcs.cli import build_parser, main

DEAD = "udpout:127.0.0.1:9"  # discard port: nothing answers

# option -> (argv before it, low, high, low excluded), from docs/cli.md
NUMERIC = {
    "--timeout": (["upload", GOLDEN, "--connect", DEAD], 0.0, math.inf, True),
    "--speedup": (["replay", SCENARIO, "--mock"], 0.0, 1e5, True),
    "--alt-tolerance-m": (["replay", SCENARIO, "--mock"], 0.0, math.inf, False),
    "--separation-tolerance-m": (["replay", SCENARIO, "--mock"], 0.0, math.inf, False),
    "--spread-tolerance-s": (["replay", SCENARIO, "--mock"], 0.0, math.inf, False),
    "--deviation-tolerance-m": (["replay", SCENARIO, "--mock"], 0.0, math.inf, False),
    "--time-limit-s": (["replay", SCENARIO, "--mock"], 0.0, math.inf, True),
}
SITL_SPEEDUP = (["sitl", SCENARIO], 0.0, 1000.0, True)
DEMO_SPEEDUP = (["demo"], 0.0, 1e5, True)

number_text = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**6, 10**6).map(str),
    st.sampled_from(["nan", "-nan", "inf", "-inf", "1e400", "0", "-0", "1e-320", "1e5", "100000.0001", "1000",
                     "1000.5", " 5", "5 ", "0x10", "1_000", "", "five", "١٢", "+3"]),
    st.text(max_size=6))


def _valid(text: str, low: float, high: float, low_open: bool) -> bool:
    try:
        v = float(text)
    except ValueError:
        return False
    return math.isfinite(v) and (v > low if low_open else v >= low) and v <= high


def _run(capsys, argv):
    capsys.readouterr()
    code = main([str(a) for a in argv])
    got = capsys.readouterr()
    return code, got.out, got.err


@fuzz_settings(120)
@given(option=st.sampled_from(sorted(NUMERIC) + ["sitl --speedup", "demo --speedup"]), text=number_text,
       as_json=st.booleans())
def test_fuzz_numeric_options(capsys, tmp_path_factory, option, text, as_json):
    count("cli_options")
    if option == "sitl --speedup":
        (prefix, lo, hi, lo_open), name = SITL_SPEEDUP, "--speedup"
    elif option == "demo --speedup":
        (prefix, lo, hi, lo_open), name = DEMO_SPEEDUP, "--speedup"
    else:
        (prefix, lo, hi, lo_open), name = NUMERIC[option], option
    out_dir = tmp_path_factory.mktemp("cli") / "out"
    argv = list(prefix) + [f"{name}={text}"] + (["--out", out_dir] if prefix[0] in ("replay", "demo") else [])
    if _valid(text, lo, hi, lo_open):
        args = build_parser().parse_args([str(a) for a in argv])
        assert getattr(args, name[2:].replace("-", "_")) == float(text)
        return
    code, out, err = _run(capsys, argv + (["--json"] if as_json else []))
    assert code == 2, (argv, code, err)
    assert one_line(err) and f"argument {name}" in err and "Traceback" not in err
    assert not out_dir.exists(), "something was written before the bad option was refused"
    if as_json:
        doc = json.loads(out)
        assert doc["ok"] is False and doc["exit_code"] == 2


@fuzz_settings(60)
@given(text=st.one_of(st.integers(-2**70, 2**70).map(str), st.text(alphabet="0123456789-+ e", max_size=22),
                      st.sampled_from([str(2**63), str(2**63 - 1), "-1", "0", "1.0", "1e3", ""])))
def test_fuzz_seed(capsys, tmp_path_factory, text):
    count("cli_options")
    out_dir = tmp_path_factory.mktemp("seed") / "out"
    argv = ["plan", SCENARIO, f"--seed={text}", "--out", out_dir]
    ok = re.fullmatch(r"\s*[+-]?[0-9_]+\s*", text) is not None
    if ok:
        try:
            ok = 0 <= int(text) < 2**63
        except ValueError:
            ok = False
    if ok:
        assert build_parser().parse_args([str(a) for a in argv]).seed == int(text)
        return
    code, out, err = _run(capsys, argv)
    assert code == 2 and one_line(err) and "--seed" in err
    assert not out_dir.exists()


def _sysids_oracle(parts):
    out = []
    for part in parts:
        for p in part.split(","):
            if not re.fullmatch(r"\s*[0-9]+\s*", p) or not 1 <= int(p) <= 254:
                return None
            out.append(int(p))
    return sorted(set(out))


@fuzz_settings(80)
@given(parts=st.lists(st.one_of(st.text(alphabet="0123456789, -x", max_size=10),
                                st.sampled_from(["1,,2", "0", "255", "254", "1, 2", ",", "99999999999999999999"])),
                      min_size=1, max_size=3))
def test_fuzz_sysid(parts):
    """``--sysid`` lists: the vehicles when every entry is an integer 1..254, else bad input."""
    from gcs.cli.output import EXIT_INPUT, _Fail
    from gcs.cli.steps import _sysids

    count("cli_options")
    want = _sysids_oracle(parts)
    args = argparse.Namespace(sysid=parts, timeout=0.01, connect=[DEAD])
    try:
        got = _sysids(args, None)
    except _Fail as e:
        assert want is None and e.code == EXIT_INPUT and one_line(str(e)) and "--sysid" in str(e), (parts, e)
        return
    assert got == want, parts


_NET = ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin")
url_text = st.one_of(
    st.tuples(st.sampled_from(_NET + ("UDPOUT", "http", "")), st.sampled_from(["127.0.0.1", "", "localhost", "::1"]),
              st.one_of(st.integers(-5, 70000).map(str), st.sampled_from(["", "x", "١٢٣", "+80", "0080"])))
    .map(lambda t: f"{t[0]}:{t[1]}:{t[2]}"),
    st.tuples(st.sampled_from(["/dev/ttyUSB0", "COM3", "", "C:\\x"]),
              st.one_of(st.integers(-1, 10**7).map(str), st.sampled_from(["", "fast", "57600 "])))
    .map(lambda t: f"{t[0]},{t[1]}" if t[1] else t[0]),
    st.text(max_size=20))


def _url_oracle(url: str) -> bool:
    """The documented shapes: PROTO:HOST:PORT (port 1-65535, ASCII digits, a host) or a serial
    device with an optional positive ASCII-digit baud rate."""
    proto, sep, rest = url.partition(":")
    if sep and proto.lower() in _NET:
        host, sep2, port = rest.rpartition(":")
        return bool(sep2 and host and re.fullmatch(r"[0-9]{1,5}", port) and 0 < int(port) < 65536)
    dev, comma, baud = url.partition(",")
    if comma and not (re.fullmatch(r"[0-9]{1,8}", baud) and int(baud) > 0):
        return False
    return bool(dev) and (":" not in dev or re.match(r"^[A-Za-z]:\\", dev) is not None)


@fuzz_settings(120)
@given(url=url_text)
def test_fuzz_connection_strings(url):
    """Every --connect string goes through gcs.app.vehicles.check_url: the documented shapes are
    taken, anything else is one line of bad input naming the string."""
    from gcs.app.errors import InputError
    from gcs.app.vehicles import check_url, connection_arg

    count("connection")
    want = _url_oracle(url)
    try:
        check_url(url)
        got = True
    except InputError as e:
        got = False
        assert one_line(str(e)) and "--connect" in str(e)
    assert got == want, url
    if got:
        assert connection_arg([url], [1, 2]) == url


key_text = st.one_of(
    st.text(alphabet="0123456789abcdefABCDEF", min_size=60, max_size=68),
    st.binary(min_size=30, max_size=34).map(lambda b: b.hex()),
    st.text(max_size=70))


@fuzz_settings(80)
@given(key=key_text, in_file=st.booleans(), raw=st.booleans())
def test_fuzz_signing_keys(tmp_path_factory, key, in_file, raw):
    """--signing-key / --current-key: 64 hex digits (or a file with them, or 32 raw bytes) give the
    key, anything else one line of bad input; never another exception."""
    from gcs.link.connection import load_signing_key

    count("keys")
    arg = key
    if in_file:
        p = tmp_path_factory.mktemp("key") / "key"
        p.write_bytes(bytes.fromhex(key) if raw and re.fullmatch(r"[0-9a-fA-F]{64}", key) else key.encode())
        arg = str(p)
    want = re.fullmatch(r"\s*[0-9a-fA-F]{64}\s*", key) is not None
    try:
        got = load_signing_key(arg)
    except ValueError as e:
        assert not want and one_line(str(e)), (key, e)
        return
    assert want and got == bytes.fromhex(key.strip()), key


def test_fuzz_signing_key_file_naming_itself(tmp_path):
    """A key file whose text is its own path (or another file's) is not followed: bad input."""
    from gcs.link.connection import load_signing_key

    count("keys")
    p = tmp_path / "key"
    p.write_text(str(p))
    try:
        load_signing_key(str(p))
        raise AssertionError("accepted")
    except ValueError as e:
        assert one_line(str(e))


PLAN_JSON = json.load(open(os.path.join(GOLDEN, "plan.json")))


@fuzz_settings(25)
@given(data=st.data())
def test_fuzz_export_of_mutated_plan_json(capsys, tmp_path_factory, data):
    """``gcs export`` of a mutated plan.json: no exit 4, one line on failure, and a refused input
    leaves the --out folder unwritten."""
    count("cli_files")
    path, _ = data.draw(st.sampled_from(paths(PLAN_JSON)), label="path")
    doc = set_at(PLAN_JSON, path, data.draw(json_values, label="value"))
    d = tmp_path_factory.mktemp("exp")
    (d / "plan.json").write_text(json.dumps(doc))
    out_dir = d / "out"
    code, out, err = _run(capsys, ["export", d / "plan.json", "--scenario", SCENARIO, "--out", out_dir, "-q"])
    assert code in (0, 1, 2), (code, err)
    if code != 0:
        assert one_line(err) and "Traceback" not in err
        assert not out_dir.exists() or not os.listdir(out_dir), "files written for a refused input"


@fuzz_settings(25)
@given(data=st.data())
def test_fuzz_upload_of_mutated_plan_file(capsys, tmp_path_factory, data):
    """``gcs upload`` of a mutated .plan to no vehicle: bad input (2) or unreachable (3), never
    0 or 4; a .plan the schema refuses is refused before any link is opened."""
    count("cli_files")
    base = json.load(open(os.path.join(GOLDEN, "uav1.plan")))
    path, _ = data.draw(st.sampled_from(paths(base)), label="path")
    doc = set_at(base, path, data.draw(json_values, label="value"))
    f = tmp_path_factory.mktemp("up") / "uav1.plan"
    f.write_text(json.dumps(doc))
    code, out, err = _run(capsys, ["upload", f, "--connect", DEAD, "--timeout", "0.05", "--no-limit-check",
                                   "--json"])
    assert code in (2, 3), (code, err)
    assert one_line(err) and "Traceback" not in err
    assert json.loads(out)["exit_code"] == code


SUBPROCESS_CASES = [
    ["replay", SCENARIO, "--mock", "--speedup", "nan"],
    ["upload", os.path.join(GOLDEN, "uav1.waypoints"), "--connect", "udpout::14550"],
    ["download", "--connect", DEAD, "--sysid", "1,,2", "--json"],
    ["export", os.path.join(ROOT, "README.md"), "--out", "/nonexistent/x"],
]


def test_fuzz_cli_subprocess_sample(tmp_path):
    """A few of the above through a real ``python -m gcs`` process: exit 2, one line, no traceback."""
    for argv in SUBPROCESS_CASES:
        count("cli_subprocess")
        got = subprocess.run([sys.executable, "-m", "gcs", *map(str, argv)], capture_output=True, text=True,
                             timeout=120, cwd=tmp_path)
        assert got.returncode == 2, (argv, got.stderr)
        assert "Traceback" not in got.stderr and one_line(got.stderr), got.stderr
        if "--json" in argv:
            assert json.loads(got.stdout)["exit_code"] == 2
        assert not os.listdir(tmp_path)


# sitl-mock's numeric options, from docs/cli.md: option -> (low, high, low excluded)
MOCK_NUMERIC = {"--speedup": (0.0, 1e5, True), "--ready-s": (0.0, 1e6, False), "--latency-ms": (0.0, 60000.0, False),
                "--jitter-ms": (0.0, 60000.0, False), "--boot-no-space-s": (0.0, 1e6, False),
                "--loss": (0.0, 1.0, False), "--duplicate": (0.0, 1.0, False), "--reorder": (0.0, 1.0, False)}


@fuzz_settings(80)
@given(option=st.sampled_from(sorted(MOCK_NUMERIC)), text=number_text)
def test_fuzz_sitl_mock_numeric_options(capsys, option, text):
    """``sitl-mock`` refuses a non-finite or out-of-range number in its parser (exit 2, one line),
    before any vehicle starts (``--speedup nan`` ran with a clock that never moved)."""
    import pytest

    from sitl_mock.__main__ import build_parser as mock_parser

    count("cli_options")
    lo, hi, lo_open = MOCK_NUMERIC[option]
    argv = [f"{option}={text}"]
    if _valid(text, lo, hi, lo_open):
        assert getattr(mock_parser().parse_args(argv), option[2:].replace("-", "_")) == float(text)
        return
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        mock_parser().parse_args(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"argument {option}" in err.strip().splitlines()[-1]


SCENARIO_LINES = open(SCENARIO).read().splitlines()
NUMBER_LINES = [k for k, ln in enumerate(SCENARIO_LINES)
                if re.match(r"^\s*\w+\s*=\s*-?[0-9][0-9.e+-]*\s*(#.*)?$", ln)]


@fuzz_settings(25)
@given(line=st.sampled_from(NUMBER_LINES), bad=st.sampled_from(["nan", "inf", "-inf", '"12"', "true", "[1, 2]",
                                                                "{ a = 1 }"]),
       command=st.sampled_from(["plan", "export", "fly", "replay"]))
def test_fuzz_cli_scenario_with_a_non_number(capsys, tmp_path_factory, line, bad, command):
    """A scenario whose number is NaN, inf, a string, a bool, an array or a table, given to any
    command that reads a scenario: exit 2, one line naming the file and the key, nothing written."""
    count("cli_files")
    lines = list(SCENARIO_LINES)
    key = lines[line].split("=")[0].strip()
    lines[line] = f"{key} = {bad}"
    d = tmp_path_factory.mktemp("sc")
    f = d / "s.toml"
    f.write_text("\n".join(lines) + "\n")
    out_dir = d / "out"
    argv = {"plan": ["plan", f, "--out", out_dir], "export": ["export", f, "--out", out_dir],
            "fly": ["fly", f, "--out", out_dir, "--connect", DEAD],
            "replay": ["replay", f, "--mock", "--out", out_dir]}[command]
    code, out, err = _run(capsys, argv + ["-q"])
    assert code == 2, (command, key, bad, err)
    assert one_line(err) and str(f) in err and key in err
    assert not out_dir.exists()
