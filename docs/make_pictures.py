"""Write the documentation's pictures from the code, never by hand.

``docs/paper_scenario2_terrain_3d.png`` (README and docs/index.md) is the ``terrain_3d.png`` that
``gcs plan missions/paper_scenario2.toml`` draws, planned here with the scenario's own seed
(through :mod:`gcs.app.planning`, as the command plans).  With ``--view``, also the web view's
screenshots on docs/view.md, taken by headless Chromium (Debian's ``chromium`` and
``chromium-driver``): ``docs/view_plan.png``, the plan's ``plan.html`` opened from disk with the
slider at mid-flight, and ``docs/view_live.png``, the live page of a mock replay of
``missions/paper_scenario2_dynamic.toml`` (``gcs replay --mock --view``) once both threats are
known::

    .venv/bin/python docs/make_pictures.py           # the plan picture
    .venv/bin/python docs/make_pictures.py --view    # and the view's screenshots
"""
from __future__ import annotations

import argparse
import pathlib
import re
import shutil
import subprocess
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


def view_pictures(work: pathlib.Path) -> None:
    """The web view's screenshots into docs/ (plan.html from disk, a live replay's page)."""
    sys.path.insert(0, str(ROOT))
    from tests.support.browser import Browser, missing

    if missing():
        raise SystemExit(f"make_pictures: no browser for --view: {missing()}")
    with Browser(width=1400, height=1150) as b:  # a viewport ~900 px high: the legend under the map in the picture
        b.open((work / "plan.html").as_uri())
        b.wait_for_page()
        b.set_slider(0.5)
        b.wait_for("Bokeh.documents[0].get_model_by_name('trails').data_source.data.xs.length > 0")
        b.screenshot(HERE / "view_plan.png")
        print("wrote docs/view_plan.png")
        live_picture(b, work / "live")


def live_picture(b, out: pathlib.Path) -> None:
    """The live page of a mock replay of the dynamic scenario once both threats are known."""
    cmd = [sys.executable, "-m", "gcs", "replay", str(ROOT / "missions" / "paper_scenario2_dynamic.toml"), "--mock",
           "--speedup", "20", "--out", str(out), "--view", "--view-wait-s", "120", "-q"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = next(m.group(1) for line in proc.stdout if (m := re.search(r"view: (http://\S+)", line)))
        b.open(url)
        b.wait_for_page()
        b.wait_for("Bokeh.documents[0].get_model_by_name('time').value >= 640", 600)
        b.screenshot(HERE / "view_live.png")
        print("wrote docs/view_live.png")
    finally:
        proc.kill()
        proc.wait(60)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--view", action="store_true", help="also the web view's screenshots (needs chromium)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="gcs-docs-") as tmp:
        work = plan_picture(pathlib.Path(tmp))
        if args.view:
            view_pictures(work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
