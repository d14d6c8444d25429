"""What to plan or fly: a scenario TOML, a ``plan.json`` or a folder holding one, resolved into
(scenario, plan or None, folder of mission files or None); a ``plan.json`` is checked against
its scenario on the way in (:mod:`gcs.app.plan_checks`).

* :func:`load_inputs`: ``SCENARIO | plan.json | DIR``;
* :func:`load_scenario`, :func:`load_plan`: one file each, a missing or malformed one reported
  as :class:`InputError` in one line;
* :func:`scenario_of`: the scenario (vehicle types) behind a folder of mission files, for the
  limit check before an upload;
* :func:`missions_to_fly`: a folder's own mission files as they are, else the plan's missions
  built (what a replay flies).
"""
from __future__ import annotations

import json
from pathlib import Path

import planner
from planner import PlanResult, Scenario, ScenarioError

from ..mission.build import build_missions
from ..mission.items import Mission
from .errors import InputError
from .missions import PLAN_FILE, has_mission_files, load_missions
from .plan_checks import PlanCheckError, recheck_plan


def load_scenario(path) -> Scenario:
    """``planner.load_scenario`` with a missing file reported as :class:`InputError`."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{path}: no such file")
    if p.is_dir():
        raise InputError(f"{path}: is a folder, expected a scenario .toml file")
    return planner.load_scenario(p)


def load_plan(path) -> tuple[PlanResult, str | None]:
    """(plan, the scenario path recorded in it or None); a malformed file is :class:`InputError`."""
    try:
        plan = PlanResult.load(path)
    except ValueError as e:
        raise InputError(str(e)) from None
    try:
        with open(path) as f:
            recorded = json.load(f).get("scenario_path")
    except (OSError, ValueError, AttributeError):
        recorded = None
    if recorded is not None and not isinstance(recorded, str):
        raise InputError(f"{path}: 'scenario_path' must be a string (a scenario .toml), got {recorded!r}")
    return plan, recorded


def load_inputs(arg, scenario_path=None) -> tuple[Scenario, PlanResult | None, str | None]:
    """Resolve ``SCENARIO | plan.json | DIR`` (see the module docstring).

    ``scenario_path`` (``--scenario``) overrides the path recorded in ``plan.json``.  For a
    folder, the folder itself is returned as the place of its mission files.
    """
    p = Path(arg)
    if not p.exists():
        raise InputError(f"{arg}: no such file or folder")
    folder = None
    if p.is_dir():
        folder = str(p)
        p = p / PLAN_FILE
        if not p.exists():
            raise InputError(f"{arg}: folder has no {PLAN_FILE} (write one with 'gcs plan SCENARIO --out {arg}')")
    if p.suffix.lower() == ".toml":
        if scenario_path is not None:  # --scenario is for a plan.json: never silently ignored
            if not Path(scenario_path).is_file():
                raise InputError(f"{scenario_path}: no such file (--scenario)")
            if Path(scenario_path).resolve() != p.resolve():
                raise InputError(f"--scenario {scenario_path}: {arg} is a scenario already; --scenario "
                                 "names the scenario of a plan.json")
        return load_scenario(p), None, folder
    plan, recorded = load_plan(p)
    sp = scenario_path or recorded
    if sp is None:
        raise InputError(f"{p}: no scenario recorded in it; give the scenario with --scenario FILE")
    if scenario_path is None and not Path(sp).exists():
        rel = p.parent / Path(sp).name
        if rel.exists():
            sp = str(rel)
        else:
            raise InputError(f"{p}: its scenario {sp} does not exist; give it with --scenario FILE")
    scenario = load_scenario(sp)
    if plan.scenario != scenario.name:
        raise InputError(f"{p}: plan is of scenario {plan.scenario!r} but {sp} is {scenario.name!r}")
    recheck_plan(plan, scenario, p)  # a hand-edited plan.json: separation and paths checked again
    return scenario, plan, folder


def plan_inputs_of(paths) -> tuple[Scenario | None, PlanResult | None]:
    """(scenario, plan) behind mission files that are one folder with a ``plan.json`` naming its
    scenario, else (None, None); raises as :func:`scenario_of`."""
    if len(paths) != 1 or not Path(paths[0]).is_dir():
        return None, None
    try:
        scenario, plan, _ = load_inputs(paths[0])
        return scenario, plan
    except PlanCheckError:
        raise
    except (InputError, ScenarioError, OSError, ValueError):
        return None, None


def scenario_of(paths) -> Scenario | None:
    """The scenario behind mission files, when they are one folder whose ``plan.json`` records
    it (``gcs plan`` / ``gcs fly`` write that); None otherwise.  Raises only
    :class:`gcs.app.plan_checks.PlanCheckError`: a ``plan.json`` that breaks its scenario."""
    return plan_inputs_of(paths)[0]


def missions_to_fly(scenario: Scenario, plan: PlanResult, folder: str | None) -> dict[int, Mission]:
    """A folder's own ``uav<sysid>`` mission files as they are (what would be flown), else the
    plan's missions built (:func:`gcs.mission.build.build_missions`, which raises
    :class:`gcs.mission.build.MissionError` on a broken limit); :class:`InputError` when the files
    are not for the plan's vehicles."""
    missions = load_missions([folder]) if folder and has_mission_files(folder) else build_missions(plan, scenario)
    want = {v.sysid for v in plan.vehicles}
    if set(missions) != want:
        raise InputError(f"mission files are for UAV {sorted(missions)} but the plan has UAV {sorted(want)}")
    return missions
