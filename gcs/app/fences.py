"""The fences a ``gcs upload`` sends with the missions: a scenario's no-fly zones as exclusion
circles on every vehicle (``gcs.mission.fence``), when the mission files are a folder whose
``plan.json`` names a scenario with zones; its ``[[rally]]`` points as their rally lists
(``gcs.mission.rally``).  A zone some path of the plan passes over is left out
(an exclusion fence holds at every altitude) and the fence's notes say so.  Once on board, the
fence is switched on with the action asked (or left off): ArduPilot's ``FENCE_ENABLE``,
``FENCE_TYPE`` and ``FENCE_ACTION``, written and read back (``gcs.link.fence_params``)."""
from __future__ import annotations

from ..link.fence_params import ACTIONS, FenceSetting, FenceState, prepare, switch
from ..mission.fence import fence_mission
from ..mission.items import Mission
from ..mission.rally import rally_mission

__all__ = ["ACTIONS", "FenceSetting", "FenceState", "fences_for", "rally_for", "check_fence_params", "switch_fences"]


def fences_for(scenario, plan, sysids) -> dict[int, Mission]:
    """{sysid: fence} for the vehicles ``sysids`` ({} when the scenario has no no-fly zone)."""
    if scenario is None or not scenario.no_fly:
        return {}
    return {s: fence_mission(scenario, s, plan, skip_overflown=True) for s in sysids}


def rally_for(scenario, sysids) -> dict[int, Mission]:
    """{sysid: rally list} for the vehicles ``sysids`` ({} when the scenario has no rally point)."""
    if scenario is None or not getattr(scenario, "rally", ()):
        return {}
    return {s: rally_mission(scenario, s) for s in sysids}


def check_fence_params(session, sysids, setting: FenceSetting, *, timeout_s: float) -> dict[int, FenceState]:
    """Before anything is uploaded: each vehicle's fence parameters read and ``setting`` checked
    against its type ({sysid: FenceState}; its ``problems`` say what cannot be done)."""
    return prepare(session, list(sysids), setting, timeout_s=timeout_s)


def switch_fences(session, states: dict[int, FenceState], setting: FenceSetting, *,
                  timeout_s: float) -> dict[int, FenceState]:
    """Once the fences are verified on board: switched on (or off) as ``setting`` says, read back."""
    return switch(session, states, setting, timeout_s=timeout_s)
