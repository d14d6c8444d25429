"""The fences a ``gcs upload`` sends with the missions: a scenario's no-fly zones as exclusion
circles on every vehicle (``gcs.mission.fence``), when the mission files are a folder whose
``plan.json`` names a scenario with zones.  A zone some path of the plan passes over is left out
(an exclusion fence holds at every altitude) and the fence's notes say so."""
from __future__ import annotations

from ..mission.fence import fence_mission
from ..mission.items import Mission


def fences_for(scenario, plan, sysids) -> dict[int, Mission]:
    """{sysid: fence} for the vehicles ``sysids`` ({} when the scenario has no no-fly zone)."""
    if scenario is None or not scenario.no_fly:
        return {}
    return {s: fence_mission(scenario, s, plan, skip_overflown=True) for s in sysids}
