"""The steps the ``gcs`` command strings together, as library functions (no printing, no exit codes).

* :func:`load_inputs`: a scenario TOML, a ``plan.json`` or a folder holding ``plan.json`` ->
  (scenario, plan or None, folder of mission files or None).
* :func:`run_plan`: plan a scenario (``planner.plan``) with an optional algorithm / seed override.
* :func:`save_plan`: ``plan.json`` with the scenario's path recorded beside the plan's own keys
  (``scenario_path``, absolute), so ``gcs export plan.json`` and ``gcs replay DIR`` find it.
  ``planner.plan_schema`` knows the key (a string); any other unknown key is refused.
* :func:`export`: the checked missions (``gcs.mission.build.build_missions``) written as
  ``uav<sysid>.waypoints``, ``uav<sysid>.plan`` and/or ``plan.geojson``; nothing is written
  unless every vehicle's mission passes its limit checks.
* :func:`load_missions`: mission files (``.waypoints`` or ``.plan``) or a folder of them ->
  {sysid: Mission}, the sysid from ``uav<N>`` in each file name.
* :func:`check_limits`: the vehicles' types and limits (HEARTBEAT, parameters) against their
  missions before an upload (``gcs.link.vehicle_limits``); :func:`scenario_of` finds the scenario
  (vehicle types) of a folder of mission files.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import planner
from planner import PlanResult, Scenario, ScenarioError

from .mission.items import Mission
from .mission.build import build_missions
from .mission.geodesy import mission_home

FORMATS = ("waypoints", "plan", "geojson")
PLAN_FILE = "plan.json"


class InputError(ValueError):
    """Bad input the user can fix: a missing or unreadable file, a wrong option value."""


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
    from .plan_checks import recheck_plan

    recheck_plan(plan, scenario, p)  # a hand-edited plan.json: separation and paths checked again
    return scenario, plan, folder


def with_overrides(scenario: Scenario, algorithm: str | None = None, seed: int | None = None) -> Scenario:
    """The scenario with ``[algorithm] name`` and/or ``seed`` replaced (validated)."""
    from planner.scenario import ALGORITHMS

    changes = {}
    if algorithm is not None:
        if algorithm not in ALGORITHMS:
            raise InputError(f"--algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
        changes["name"] = algorithm
    if seed is not None:
        if seed < 0:
            raise InputError(f"--seed must be >= 0, got {seed}")
        changes["seed"] = int(seed)
    return scenario.replace(algorithm=changes) if changes else scenario


def run_plan(scenario: Scenario, *, callback=None) -> PlanResult:
    """``planner.plan(scenario, callback=callback)`` (the seed is the scenario's)."""
    return planner.plan(scenario, callback=callback)


def save_plan(plan: PlanResult, path, scenario: Scenario) -> str:
    """Write ``plan.json`` (atomically) with ``scenario_path`` = the scenario's absolute path."""
    d = plan.to_dict()
    if scenario.source:
        d["scenario_path"] = os.path.abspath(scenario.source)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(d, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)
    return path


def parse_formats(text: str) -> list[str]:
    """``"waypoints,plan"`` -> ["waypoints", "plan"]; unknown names are :class:`InputError`."""
    out = [f.strip().lower() for f in text.split(",") if f.strip()]
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise InputError(f"--format takes a comma-separated list of {', '.join(FORMATS)}; got {text!r}")
    return list(dict.fromkeys(out))


def export(plan: PlanResult, scenario: Scenario, out_dir, formats=FORMATS) -> tuple[dict[int, Mission], list[str]]:
    """Build the checked missions and write the requested formats; returns (missions, paths).

    Raises :class:`gcs.mission.build.MissionError` (a limit) before anything is written.
    """
    from .mission.geojson import write_geojson
    from .mission.waypoints import write_plan, write_waypoints

    missions = build_missions(plan, scenario)
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for sysid, m in missions.items():
        vp = plan.vehicle(sysid)
        if "waypoints" in formats:
            p = os.path.join(out_dir, f"uav{sysid}.waypoints")
            write_waypoints(m, p)
            written.append(p)
        if "plan" in formats:
            p = os.path.join(out_dir, f"uav{sysid}.plan")
            write_plan(m, p, firmware=scenario.mission.firmware, home=mission_home(vp, scenario),
                       cruise_speed_m_s=vp.speed_m_s)
            written.append(p)
    if "geojson" in formats:
        written.append(write_geojson(plan, scenario, os.path.join(out_dir, "plan.geojson")))
    return missions, written


_MISSION_EXT = (".waypoints", ".plan")


def mission_files(paths) -> list[str]:
    """Expand FILES|DIR: a folder gives its ``*.waypoints`` (else its ``*.plan``) files."""
    out = []
    for a in paths:
        p = Path(a)
        if p.is_dir():
            wps = sorted(p.glob("*.waypoints")) or sorted(p.glob("*.plan"))
            if not wps:
                raise InputError(f"{a}: folder has no .waypoints or .plan files")
            out += [str(x) for x in wps]
        elif p.exists():
            if p.suffix.lower() not in _MISSION_EXT:
                raise InputError(f"{a}: not a mission file (expected .waypoints or .plan)")
            out.append(str(p))
        else:
            raise InputError(f"{a}: no such file or folder")
    return out


def load_missions(paths) -> dict[int, Mission]:
    """{sysid: Mission} from FILES|DIR (sysid from ``uav<N>`` in the name; sorted by sysid).

    Raises :class:`InputError` for a missing file, a name without a sysid or two files for one
    sysid, and :class:`gcs.mission.waypoints.WaypointsFileError` (line number) for a malformed file
    or an item outside :class:`gcs.mission.schema.ItemSchema` (latitude, longitude, altitude, count).
    """
    from .mission.schema import check_mission
    from .mission.waypoints import read_plan, read_waypoints

    out: dict[int, Mission] = {}
    for f in mission_files(paths):
        m = re.search(r"uav(\d+)", os.path.basename(f))
        if not m or not 1 <= int(m.group(1)) <= 254:
            raise InputError(f"{f}: cannot tell the vehicle: name mission files uav<sysid>.waypoints")
        sysid = int(m.group(1))
        if sysid in out:
            raise InputError(f"{f}: a second mission for vehicle {sysid}")
        if f.lower().endswith(".plan"):
            mission = read_plan(f, sysid=sysid)[0]
        else:
            mission = read_waypoints(f, sysid=sysid)
        out[sysid] = check_mission(mission, f)  # the item schema (ranges, count) whatever the format
    return dict(sorted(out.items()))


def scenario_of(paths) -> Scenario | None:
    """The scenario behind mission files, when they are one folder whose ``plan.json`` records
    it (``gcs plan`` / ``gcs fly`` write that); None otherwise.  Raises only
    :class:`gcs.plan_checks.PlanCheckError`: a ``plan.json`` that breaks its scenario."""
    from .plan_checks import PlanCheckError

    if len(paths) != 1 or not Path(paths[0]).is_dir():
        return None
    try:
        return load_inputs(paths[0])[0]
    except PlanCheckError:
        raise
    except (InputError, ScenarioError, OSError, ValueError):
        return None


def check_limits(connection, missions: dict[int, Mission], scenario: Scenario | None = None, *,
                 set_params: bool = False, signing_key=None, timeout_s: float = 5.0):
    """(problems, {sysid: VehicleInfo}): every vehicle's type and limits read over MAVLink and
    compared with its mission (``gcs.link.vehicle_limits.check_vehicles``); with ``set_params`` the
    parameters that make it fit are written first.  Nothing is uploaded here."""
    from .link.vehicle_limits import check_vehicles

    infos: dict = {}
    problems = check_vehicles(connection, missions, scenario, set_params=set_params, signing_key=signing_key,
                              timeout_s=timeout_s, infos=infos)
    return problems, infos


_NET = ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin")


def check_url(url: str) -> str:
    """A pymavlink connection string checked for shape: ``udpout:HOST:PORT`` (udp, udpin,
    udpbcast, tcp, tcpin alike) or a serial device ``/dev/ttyUSB0[,BAUD]`` / ``COM3[,BAUD]``."""
    shown = url if url.isprintable() else repr(url)  # one line whatever the string holds
    proto, sep, rest = url.partition(":")
    if sep and proto.lower() in _NET:
        host, sep2, port = rest.rpartition(":")
        # ASCII digits only: str.isdigit() takes other scripts' digits, which sockets do not
        if not sep2 or not host.strip() or not re.fullmatch(r"[0-9]{1,5}", port) or not 0 < int(port) < 65536:
            raise InputError(f"--connect {shown}: expected {proto}:HOST:PORT with a host and a port 1-65535, "
                             "e.g. udpout:127.0.0.1:14550")
        return url
    dev, comma, baud = url.partition(",")
    if comma and not (re.fullmatch(r"[0-9]{1,8}", baud) and int(baud) > 0):
        raise InputError(f"--connect {shown}: baud rate {baud!r} is not a positive number (e.g. /dev/ttyUSB0,57600)")
    if not dev or (":" in dev and not re.match(r"^[A-Za-z]:\\", dev)):
        raise InputError(f"--connect {shown}: not a connection string (udpout:HOST:PORT, tcp:HOST:PORT, "
                         "or a serial device such as /dev/ttyUSB0,57600)")
    return url


def connection_arg(urls: list[str], sysids) -> str | list[str]:
    """One URL for all vehicles, or one per vehicle in sysid order (else :class:`InputError`)."""
    sysids = list(sysids)
    urls = [check_url(u) for u in urls]
    if len(urls) == 1:
        return urls[0]
    if len(urls) != len(sysids):
        raise InputError(f"{len(urls)} --connect URLs for {len(sysids)} vehicles ({', '.join(map(str, sysids))}): "
                         "give one URL, or one per vehicle in sysid order")
    return list(urls)


__all__ = ["FORMATS", "InputError", "ScenarioError", "check_limits", "connection_arg", "export", "load_inputs",
           "load_missions", "load_plan", "load_scenario", "mission_files", "parse_formats", "run_plan",
           "save_plan", "scenario_of", "with_overrides"]
