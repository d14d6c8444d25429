"""The documentation: the generated CLI page is fresh, every link inside the repository resolves
(file and anchor), no page links outside it, and the MkDocs site builds with --strict.

The link and anchor checks are this test's own (GitHub-style heading slugs), not MkDocs's, so
they hold for the README as GitHub shows it too.
"""
from __future__ import annotations

import importlib.util
import math
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
REFRESH = ".venv/bin/python docs/gen_cli.py"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]

_FENCE = re.compile(r"^```.*?^```", re.S | re.M)
_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_URL = re.compile(r"\bhttps?://|\bwww\.", re.I)


def _gen_cli():
    spec = importlib.util.spec_from_file_location("gen_cli", DOCS / "gen_cli.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _prose(text: str) -> str:
    """The text without fenced blocks and code spans (links are not taken from code)."""
    return _CODE.sub("", _FENCE.sub("", text))


def slug(heading: str) -> str:
    """GitHub's (and MkDocs toc's, for these headings) anchor of a heading."""
    s = re.sub(r"`|\*\*|\*|\[|\]\([^)]*\)", "", heading.strip()).lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(path: pathlib.Path) -> set[str]:
    out, seen = set(), {}
    for line in _FENCE.sub("", path.read_text()).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def test_slug_matches_github_style():
    assert slug("`gcs plan` and `plan.json`") == "gcs-plan-and-planjson"
    assert slug("Mock vehicles (`sitl_mock`)") == "mock-vehicles-sitl_mock"
    assert slug("A five-minute tour") == "a-five-minute-tour"


def test_cli_reference_is_fresh():
    """docs/cli.md is exactly what the generator writes from today's parsers."""
    text = _gen_cli().render()
    committed = (DOCS / "cli.md").read_text()
    assert committed == text, f"docs/cli.md is stale: run {REFRESH} to refresh"


def test_module_index_is_fresh():
    """docs/modules.md names every module of the packages with its docstring's first paragraph."""
    text = _gen_cli().render_modules()
    assert (DOCS / "modules.md").read_text() == text, f"docs/modules.md is stale: run {REFRESH} to refresh"
    for pkg in ("planner", "gcs", "sitl_mock"):
        for f in (ROOT / pkg).glob("*.py"):
            if f.name != "__init__.py" and f"`{pkg}/{f.name}`" not in text and _tracked(f):
                pytest.fail(f"docs/modules.md does not name {pkg}/{f.name}")


def _tracked(path: pathlib.Path) -> bool:
    r = subprocess.run(["git", "ls-files", "--error-unmatch", str(path)], cwd=ROOT, capture_output=True, timeout=30)
    return r.returncode == 0


def test_scenario_key_tables_are_fresh():
    """docs/scenario.md's key tables are exactly what the generator writes from the scenario's tables."""
    text = _gen_cli().render_scenario()
    assert (DOCS / "scenario.md").read_text() == text, f"docs/scenario.md is stale: run {REFRESH} to refresh"


def test_cli_reference_lists_every_command_and_option():
    """Every subcommand of gcs and every option of each appears in the page (the generator
    cannot silently skip one)."""
    from gcs.cli import build_parser

    gen = _gen_cli()
    text = (DOCS / "cli.md").read_text()
    for name, _, sp in gen._subcommands(build_parser()):
        section = text.split(f"## `gcs {name}`", 1)
        assert len(section) == 2, f"gcs {name} missing from docs/cli.md"
        body = section[1].split("\n## ", 1)[0]
        for a in sp._actions:
            if a.help == "==SUPPRESS==":  # hidden on purpose: an old name (gcs replay --sitl, now --mock)
                continue
            for opt in a.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"`{opt}`" in body, f"gcs {name} {opt} missing from docs/cli.md"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve_and_stay_inside(page):
    text = page.read_text()
    assert not _URL.search(text), f"{page.name}: a link or address outside the repository: " \
                                  f"{_URL.search(text).group(0)!r}"
    bad = []
    for target in _LINK.findall(_prose(text)):
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(f"{target}: no file {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}")
            continue
        if not dest.is_relative_to(ROOT):
            bad.append(f"{target}: outside the repository")
        elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not bad, f"{page.relative_to(ROOT)}: broken links: " + "; ".join(bad)


_REPO_PATH = re.compile(r"`((?:gcs|planner|sitl_mock|tests|bench|missions|docs|\.ci)/[^`\s]*)`")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_paths_named_exist(page):
    """A code span that is a repository path (`gcs/link/uploader.py`, `tests/sitl/`,
    `tests/sitl/test_contract_*.py`) names something that exists: modules move, docs must follow."""
    missing = sorted({m.group(1) for m in _REPO_PATH.finditer(page.read_text())
                      if not list(ROOT.glob(m.group(1).rstrip("/").split("::")[0]))})
    assert not missing, f"{page.relative_to(ROOT)} names paths that do not exist: {', '.join(missing)}"


def _snippet_imports():
    out = []
    for page in PAGES:
        for block in re.findall(r"^```python\n(.*?)^```", page.read_text(), re.S | re.M):
            for line in block.splitlines():
                m = re.match(r"^\s*from ([\w.]+) import (.+?)\s*(?:#.*)?$", line)
                if m:
                    names = [n.strip().split(" as ")[0] for n in m.group(2).strip("()").split(",")]
                    out.append((page.relative_to(ROOT).as_posix(), m.group(1), tuple(n for n in names if n)))
                m = re.match(r"^\s*import ([\w.]+)\s*(?:#.*)?$", line)
                if m:
                    out.append((page.relative_to(ROOT).as_posix(), m.group(1), ()))
    return out


@pytest.mark.parametrize("page,module,names", _snippet_imports(), ids=lambda v: str(v))
def test_python_snippets_import(page, module, names):
    """Every import in a page's Python examples works (modules move; the examples must follow)."""
    mod = importlib.import_module(module)
    for n in names:
        assert hasattr(mod, n) or importlib.util.find_spec(f"{module}.{n}") is not None, \
            f"{page}: `from {module} import {n}`: {module} has no {n}"


def test_readme_keeps_the_two_commands_that_ci_runs():
    """The README's two commands are what .ci/run runs (it adds -q to pip only)."""
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    setup = "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/gcs demo"
    tests = ".venv/bin/python -m pytest -q"
    assert f"```\n{setup}\n```" in readme and f"```\n{tests}\n```" in readme
    assert setup.replace("pip install -e", "pip install -q -e") in ci
    assert re.search(r"^" + re.escape(tests) + r"$", ci, re.M)


def test_mkdocs_builds_strict(tmp_path):
    if importlib.util.find_spec("mkdocs") is None:
        pytest.skip("mkdocs is not installed (pip install -e '.[docs]'): the site build is not checked")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"),
                        "-d", str(tmp_path / "site")], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "site" / "cli" / "index.html").exists()
    assert (tmp_path / "site" / "scenario" / "index.html").exists()


# ---------------------------------------------------------------------------------------------
# docs/scenario.md against planner/scenario.py: every key documented, ranges and defaults true

def _scenario_tables() -> dict[str, dict[str, dict[str, str]]]:
    """{table: {key: {type, required, valid, default}}} from the page's per-table key tables."""
    out, table = {}, None
    for line in (DOCS / "scenario.md").read_text().splitlines():
        m = re.match(r"^#{2,3} (.+?)\s*$", line)
        if m:
            h = m.group(1)
            table = "top" if h == "Top level" else (
                "peaks" if h.startswith("[terrain] peaks") else re.sub(r"^\[+([a-z_]+)\]+.*$", r"\1", h))
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if table and len(cells) == 6 and cells[0].startswith("`"):
            key = cells[0].strip("`[]")
            out.setdefault(table, {})[key] = dict(zip(("type", "required", "valid", "default"), cells[1:5]))
    return out


def _valid_keys() -> dict[str, tuple[str, ...]]:
    from planner.scenario import table_keys

    return table_keys()


def test_scenario_page_lists_every_key_the_loader_accepts():
    doc, valid = _scenario_tables(), _valid_keys()
    assert set(doc) == set(valid), f"docs/scenario.md tables {sorted(doc)} != the loader's {sorted(valid)}"
    for table, keys in valid.items():
        assert set(doc[table]) == set(keys), (
            f"docs/scenario.md [{table}]: missing {sorted(set(keys) - set(doc[table]))}, "
            f"not accepted {sorted(set(doc[table]) - set(keys))}")


def _base_doc() -> dict:
    """A small valid scenario with one of every optional table."""
    return {
        "name": "docs-probe",
        "origin": {"lat_deg": -35.36, "lon_deg": 149.16, "alt_m": 584.0},
        "airspace": {"x_km": [0.0, 20.0], "y_km": [0.0, 20.0], "z_max_km": 2.0},
        "terrain": {"kind": "peaks", "peaks": [{"x_km": 10.0, "y_km": 10.0, "height_km": 0.5,
                                                "sx_km": 2.0, "sy_km": 2.0}]},
        "vehicle": [{"sysid": 1, "start_km": [1.0, 1.0, 0.5], "goal_km": [19.0, 19.0, 0.5],
                     "cruise_speed_m_s": 20.0, "min_speed_m_s": 15.0, "max_speed_m_s": 25.0}],
        "no_fly": [{"x_km": 15.0, "y_km": 5.0, "radius_km": 1.0, "top_km": 1.0}],
        "threat": [{"x_km": 5.0, "y_km": 15.0, "radius_km": 1.0, "top_km": 1.0, "known_s": 100.0}],
        "rally": [{"x_km": 2.0, "y_km": 3.0}],
        "constraints": {}, "algorithm": {}, "mission": {}, "environment": {},
    }


def _interval(valid: str):
    """(lo, lo_open, hi, hi_open) of a plain numeric interval cell such as '(0, 20]', else None;
    a bound that names another key is None."""
    m = re.match(r"^([\[(])([^,\]\)]+), ([^\]\)]+)([\])])$", valid.split(",  ")[0].split(", at")[0]
                 .split(", greater")[0].split(", in [")[0].split(", unique")[0])
    if not m:
        return None

    def num(s):
        s = s.strip()
        if s == "inf":
            return None
        if re.fullmatch(r"[-\d. *]+", s):
            return eval(s, {"__builtins__": {}})  # noqa: S307 - digits, '-', '.', '*' only
        return None

    return num(m.group(2)), m.group(1) == "(", num(m.group(3)), m.group(4) == ")"


def _set(doc: dict, table: str, key: str, value):
    where = {"top": doc, "peaks": doc["terrain"]["peaks"][0], "vehicle": doc["vehicle"][0],
             "no_fly": doc["no_fly"][0], "threat": doc["threat"][0], "rally": doc["rally"][0]}.get(table) or doc[table]
    where[key] = value


def _probes():
    out = []
    for table, keys in _scenario_tables().items():
        for key, row in keys.items():
            if row["type"] not in ("number", "integer"):
                continue
            iv = _interval(row["valid"])
            if iv is None:
                continue
            lo, lo_open, hi, hi_open = iv
            integer = row["type"] == "integer"
            if lo is not None:
                out.append((table, key, lo if lo_open else (lo - 1 if integer else math.nextafter(lo, -math.inf)), False))
                if not lo_open:
                    out.append((table, key, lo, True))
            if hi is not None:
                out.append((table, key, hi if hi_open else (hi + 1 if integer else math.nextafter(hi, math.inf)), False))
                if not hi_open:
                    out.append((table, key, hi, True))
    return out


@pytest.mark.parametrize("table,key,value,inside", _probes(), ids=lambda v: str(v))
def test_scenario_page_ranges_are_the_loaders(table, key, value, inside):
    """Just outside a documented bound the loader refuses the key by name; on a closed bound it
    does not call the value out of range."""
    from planner import ScenarioError
    from planner.scenario import scenario_from_dict

    doc = _base_doc()
    _set(doc, table, key, value)
    try:
        scenario_from_dict(doc, source="probe.toml")
    except ScenarioError as e:
        msg = str(e)
        if inside:
            assert not (key in msg and "out of range" in msg), f"documented as valid, refused: {msg}"
        else:
            assert key in msg, f"refused, but not naming {key}: {msg}"
        return
    assert inside, f"[{table}] {key} = {value!r} is documented as out of range but was accepted"


def test_scenario_page_defaults_are_the_loaders():
    """Every plain numeric or string default on the page is what the loader fills in."""
    from planner.scenario import scenario_from_dict

    sc = scenario_from_dict(_base_doc(), source="probe.toml")
    objs = {"constraints": sc.constraints, "algorithm": sc.algorithm, "mission": sc.mission,
            "vehicle": sc.vehicles[0]}
    checked = 0
    for table, obj in objs.items():
        for key, row in _scenario_tables()[table].items():
            d = row["default"]
            if re.fullmatch(r"-?[\d.]+", d):
                assert getattr(obj, key) == float(d), f"[{table}] {key}: page says {d}, loader {getattr(obj, key)}"
            elif re.fullmatch(r'`"[^"`]*"`', d):
                assert getattr(obj, key) == d.strip('`"'), f"[{table}] {key}: page says {d}, loader {getattr(obj, key)}"
            else:
                continue
            checked += 1
    assert checked >= 34, checked  # the page's plain defaults, so a table format change cannot skip them all
    assert sc.algorithm.grid_z_km == min(sc.algorithm.grid_km, 0.25)  # "the smaller of grid_km and 0.25"
    assert sc.vehicles[0].max_descent_m_s == sc.vehicles[0].max_climb_m_s  # "max_climb_m_s"


# ---------------------------------------------------------------------------------------------
# the README's five-minute tour, run as written

def _tour_commands() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    tour = readme.split("## A five-minute tour", 1)[1].split("\n## ", 1)[0]
    cmds = []
    for block in re.findall(r"^```\n(.*?)^```", tour, re.S | re.M):
        cmds += [line.split("  #")[0].strip() for line in block.splitlines() if line.strip()]
    return cmds


def test_readme_tour_runs_as_written(tmp_path, monkeypatch):
    """Every `gcs` command of the tour exits 0 in a fresh folder holding missions/; `sitl-mock`'s
    arguments are parsed by its own parser and the mock runs in-process on an ephemeral port (its
    address replaces the tour's 14550); `gcs sitl` (real SITL, runs until Ctrl-C) is only parsed."""
    import shlex
    import shutil

    from gcs.cli import build_parser, main
    from sitl_mock import MockFleet
    from sitl_mock.__main__ import build_parser as mock_parser

    cmds = _tour_commands()
    assert cmds[0] == ". .venv/bin/activate", cmds[0]  # the set-up's environment (not run here)
    names = [c.split()[0] + " " + c.split()[1] for c in cmds[1:]]
    assert names == ["gcs plan", "gcs export", "sitl-mock --sysids", "gcs upload", "gcs download", "gcs replay",
                     "gcs sitl"], names
    shutil.copytree(ROOT / "missions", tmp_path / "missions")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("GCS_PROGRESS", "never")
    fleet = None
    try:
        for cmd in cmds[1:]:
            argv = shlex.split(cmd)
            if argv[0] == "sitl-mock":
                a = mock_parser().parse_args(argv[1:])
                fleet = MockFleet(sysids=a.sysids, personality=a.personality, port=0, vehicle=a.vehicle)
                fleet.__enter__()
                mock_url = f"udpout:127.0.0.1:{a.port}"
                continue
            if argv[1] == "sitl":
                build_parser().parse_args(argv[1:])
                continue
            if fleet is not None:
                argv = [fleet.urls[min(fleet.urls)] if x == mock_url else x for x in argv]
            code = main(argv[1:])
            assert code == 0, f"README tour: {cmd!r} exited {code}"
    finally:
        if fleet is not None:
            fleet.__exit__(None, None, None)
    for f in ("plan.json", "terrain_3d.png", "top_view.png", "altitude.png", "convergence.png", "separation.png",
              "uav1.waypoints", "uav1.plan", "plan.geojson", "track_uav1.csv", "replay_tracks.png",
              "replay_separation.png"):
        assert (tmp_path / "out" / "s2" / f).exists(), f"the tour names out/s2/{f} but it was not written"
    assert sorted(p.name for p in (tmp_path / "out" / "check").iterdir()) == [
        "uav1.waypoints", "uav2.waypoints", "uav3.waypoints"]
