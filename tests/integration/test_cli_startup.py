"""The house's one direction of dependency (cli -> app -> the parts) and what each command loads:
``gcs download`` and ``clear`` start without the planner, scipy or matplotlib (``gcs upload`` of
many vehicles must be quick as a whole command), and no command loads matplotlib before it draws
nor Bokeh before it shows or writes a page."""
from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("matplotlib", "scipy", "planner", "PIL", "bokeh", "dask", "distributed", "pyarrow")
PARTS = ("gcs/mission", "gcs/link", "gcs/flight", "gcs/plots", "gcs/view", "planner", "sitl_mock", "ap_mission")


def _imports(path: Path) -> set[str]:
    """Every module an import statement of ``path`` names (relative ones resolved), anywhere in it."""
    pkg = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


@pytest.mark.parametrize("part", PARTS)
def test_the_parts_never_import_the_app_layer_or_the_cli(part):
    for f in sorted((ROOT / part).rglob("*.py")):
        bad = sorted(m for m in _imports(f) if m.startswith(("gcs.app", "gcs.cli")))
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}: the parts sit below gcs.app and gcs.cli"


def test_the_app_layer_never_imports_the_cli():
    for f in sorted((ROOT / "gcs" / "app").rglob("*.py")):
        bad = sorted(m for m in _imports(f) if m.startswith("gcs.cli"))
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}"


def _loaded_by(*argv) -> tuple[int, list[str]]:
    """(exit code, the heavy libraries loaded) of ``gcs ARGV`` run in a fresh interpreter."""
    code = ("import sys, json; from gcs.cli import main; rc = main(sys.argv[1:]); "
            f"print(json.dumps([rc, sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))]))")
    got = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=120, cwd=ROOT)
    rc, heavy = json.loads(got.stdout.strip().splitlines()[-1])
    return rc, heavy


@pytest.mark.parametrize("argv", [
    ("clear", "--sysid", "1", "--connect", "udpout:127.0.0.1:9", "--timeout", "0.2", "-q"),
    ("download", "--sysid", "2", "--connect", "udpout:127.0.0.1:9", "--timeout", "0.2", "-q", "--out", "/nonexistent-x"),
    ("setup-signing", "--sysid", "1", "--connect", "udpout:127.0.0.1:9", "--signing-key", "00" * 32,
     "--timeout", "0.2", "-q"),
    ("--help",),
], ids=["clear", "download", "setup-signing", "help"])
def test_vehicle_commands_load_no_planner_scipy_or_matplotlib(argv):
    rc, heavy = _loaded_by(*argv)
    assert rc in (0, 3), rc  # no vehicle answers on the discard port: exit 3
    assert heavy == [], f"gcs {argv[0]} loaded {heavy}"


def test_upload_of_waypoints_files_loads_no_planner_scipy_or_matplotlib(tmp_path):
    """``gcs upload`` of a folder of .waypoints files (no plan.json beside them: no fences to make)."""
    (tmp_path / "uav1.waypoints").write_text((ROOT / "missions" / "paper_scenario2" / "uav1.waypoints").read_text())
    rc, heavy = _loaded_by("upload", tmp_path, "--connect", "udpout:127.0.0.1:9", "--timeout", "0.2", "-q")
    assert rc in (0, 3), rc
    assert heavy == [], f"gcs upload loaded {heavy}"


def test_export_and_a_plan_without_pictures_never_load_matplotlib(tmp_path):
    rc, heavy = _loaded_by("plan", ROOT / "missions" / "paper_scenario2.toml", "--no-pictures", "--out", tmp_path, "-q")
    assert rc == 0 and "matplotlib" not in heavy and "bokeh" not in heavy, heavy
    rc, heavy = _loaded_by("export", tmp_path / "plan.json", "--out", tmp_path, "-q")
    assert rc == 0 and "matplotlib" not in heavy and "bokeh" not in heavy, heavy
