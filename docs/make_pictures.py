"""Write the documentation's pictures from the code, never by hand.

``docs/paper_scenario2_terrain_3d.png`` (README and docs/index.md) is the ``terrain_3d.png`` that
``gcs plan missions/paper_scenario2.toml`` draws, planned here with the scenario's own seed
(through :mod:`gcs.app.planning`, as the command plans)::

    .venv/bin/python docs/make_pictures.py
"""
from __future__ import annotations

import argparse
import pathlib
import shutil
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
SCENARIO = ROOT / "missions" / "paper_scenario2.toml"
TERRAIN_3D = HERE / "paper_scenario2_terrain_3d.png"


def plan_picture(work: pathlib.Path) -> pathlib.Path:
    """Plan paper scenario 2 and copy its terrain_3d.png into docs/; returns the plan folder."""
    from planner import load_scenario

    from gcs.app.planning import run_plan, save_plan_and_pictures

    scenario = load_scenario(SCENARIO)
    plan = run_plan(scenario)
    save_plan_and_pictures(plan, scenario, work)
    shutil.copyfile(work / "terrain_3d.png", TERRAIN_3D)
    print(f"wrote {TERRAIN_3D.relative_to(ROOT)} ({plan.vehicle(1).length_km:.2f} km for UAV 1)")
    return work


def main(argv=None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="gcs-docs-") as tmp:
        plan_picture(pathlib.Path(tmp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
