"""The contract between planner and missions: what ``planner.plan`` returns for the shipped
scenarios becomes missions in every frame and end, and their waypoints decode onto the path."""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

import planner
from gcs.mission.build import build_missions
from gcs.mission.geodesy import home_z_km, item_local_km

from tests.support.mission_helpers import MISSIONS

SCENARIOS = ["paper_scenario1", "paper_scenario2", "low_ceiling"]


@functools.cache
def planned(name, terrain_frame=False):
    sc = planner.load_scenario(MISSIONS / f"{name}.toml")
    if terrain_frame:  # the plan splits the legs where terrain following would stray: planned in that frame
        sc = sc.replace(mission=dataclasses.replace(sc.mission, frame="terrain"))
    return sc, planner.plan(sc)


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("frame", ["relative", "amsl", "terrain"])
@pytest.mark.parametrize("end", ["loiter", "land", "none"])
def test_planner_output_builds(name, frame, end):
    sc, plan = planned(name, frame == "terrain")
    assert plan.success, plan.message
    sc = sc.replace(mission=dataclasses.replace(sc.mission, frame=frame, end=end))
    ms = build_missions(plan, sc)
    assert sorted(ms) == sorted(v.sysid for v in sc.vehicles)
    for sysid, m in ms.items():
        vp = plan.vehicle(sysid)
        p = np.asarray(vp.path_km)
        hz = home_z_km(vp, sc)
        wps = [it for it in m.items[1:] if it.command == 16]
        assert len(wps) == len(p) - 2  # every point after the vertical climb leg
        dec = np.array([item_local_km(it, sc, hz) for it in wps])
        assert np.max(np.linalg.norm(dec - p[2:], axis=1)) < 2e-5  # 2 cm
