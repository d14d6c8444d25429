"""The fence switched on (or left off) on ArduPilot vehicles: ``FENCE_ENABLE``, ``FENCE_TYPE`` and
``FENCE_ACTION`` written with the parameter protocol (:mod:`gcs.link.params`) and verified by
reading them back.

From ArduPilot's ``libraries/AC_Fence/AC_Fence.cpp`` and ``ArduCopter/fence.cpp`` /
``ArduPlane/fence.cpp`` (commit 2598e9d4, the SITL build of ../shared/ardupilot):

* ``FENCE_TYPE`` is a bitmask: 1 maximum altitude, 2 a circle around home (``FENCE_RADIUS``), 4
  the uploaded inclusion / exclusion circles and polygons (MAV_MISSION_TYPE_FENCE), 8 minimum
  altitude.  The defaults (Copter 7, Plane 4; measured on SITL) would stop a copter 150 m from
  home or 100 m up, so the fence is switched on as type 4 alone: the uploaded zones.
* ``FENCE_ACTION``, what the vehicle does on a breach: Copter 0 report only, 1 RTL (else LAND), 2
  LAND, 3 SmartRTL (else RTL, else LAND), 4 BRAKE (else LAND); Plane 0 report only, 1 RTL, 6
  GUIDED to the fence's return point (or the nearest rally point / home).
* ArduPilot recomputes which fences are on only when ``FENCE_ENABLE`` changes (``AC_Fence::update``
  at 10 Hz), so the type and action are written first and ``FENCE_ENABLE`` after them; a vehicle
  whose fence is already on without type 4 is switched off before anything is uploaded
  (:func:`prepare`) so that switching it on again takes the new type.
* A guided destination inside a zone is refused (``check_destination_within_fence``): Copter
  answers MAV_CMD_DO_REPOSITION with FAILED, Plane with DENIED.

PX4 has other parameters (``GF_ACTION``...): its vehicles get the fence items, their parameters
are left as they are and the report says so.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..dialect import MAV
from .fence_actions import ACTIONS, TYPE_ZONES
from .params import read_vehicles, write_params
from .session import session_for
from .vehicle_limits import Problem, VehicleInfo

__all__ = ["ACTIONS", "TYPE_ZONES", "FenceSetting", "FenceState", "prepare", "switch"]

NAMES = {"enable": [("FENCE_ENABLE", 1.0)], "type": [("FENCE_TYPE", 1.0)], "action": [("FENCE_ACTION", 1.0)]}


@dataclass(frozen=True)
class FenceSetting:
    """What the user asked: the fence on with ``action`` (a name of :data:`ACTIONS`), or off."""

    on: bool = True
    action: str = "rtl"


@dataclass
class FenceState:
    """One vehicle's fence parameters: as read before, as read back after, and what was wrong."""

    sysid: int
    info: VehicleInfo | None = None
    before: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)
    note: str = ""

    @property
    def kind(self) -> str | None:
        return self.info.kind if self.info is not None else None

    def line(self) -> str:
        """What the vehicle holds, one line (its problems are printed apart)."""
        if self.note:
            return self.note
        if not self.after:
            return "fence parameters not set"
        a = self.after
        if not a.get("enable"):
            return f"fence off (FENCE_ENABLE 0, read back; FENCE_TYPE {a['type']:g}, FENCE_ACTION {a['action']:g})"
        name = next((n for n, v in ACTIONS.get(self.kind, {}).items() if v == a["action"]), "?")
        return (f"fence on: FENCE_ENABLE 1, FENCE_TYPE {a['type']:g} (the uploaded zones), "
                f"FENCE_ACTION {a['action']:g} ({name}), read back")


def _wanted(setting: FenceSetting, kind: str) -> dict:
    if not setting.on:
        return {"enable": 0.0}
    return {"type": float(TYPE_ZONES), "action": float(ACTIONS[kind][setting.action]), "enable": 1.0}


def _check(st: FenceState, setting: FenceSetting) -> None:
    i = st.info
    if i.mav_type is None:
        st.problems.append(Problem(st.sysid, "FENCE", "no HEARTBEAT: its fence parameters were not read"))
    elif i.autopilot != MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
        st.note = "not ArduPilot: its fence parameters are left as they are (ArduPilot's FENCE_* only)"
    elif i.kind not in ACTIONS:
        st.note = "vehicle type without fence actions here: its fence parameters are left as they are"
    elif missing := [n for n in NAMES if n not in i.params]:
        st.problems.append(Problem(st.sysid, "FENCE", f"no answer for {', '.join(NAMES[n][0][0] for n in missing)}"))
    elif setting.on and setting.action not in ACTIONS[i.kind]:
        st.problems.append(Problem(st.sysid, "FENCE_ACTION", f"--fence-action {setting.action} is not an Ardu"
                                   f"{i.kind.capitalize()} fence action ({', '.join(ACTIONS[i.kind])})"))


def prepare(session, sysids, setting: FenceSetting, *, timeout_s: float = 5.0, **connect) -> dict[int, FenceState]:
    """Before anything is uploaded: every vehicle's fence parameters read (one parallel round) and
    the setting checked against its type (a problem per vehicle that cannot take it); a fence on
    without type 4 is switched off now, so that :func:`switch` takes effect."""
    with session_for(session, list(sysids), **connect) as ses:
        infos = read_vehicles(ses, list(sysids), timeout_s=timeout_s, names=NAMES)
        out = {}
        for s in sysids:
            st = out[s] = FenceState(s, infos[s], before=dict(infos[s].params))
            _check(st, setting)
        off = {s: {"enable": 0.0} for s, st in out.items() if setting.on and _active(st)
               and st.before["enable"] and not int(st.before["type"]) & TYPE_ZONES}
        if off:
            for p in write_params(ses, list(off), infos, off, timeout_s=timeout_s):
                out[p.sysid].problems.append(p)
    return out


def _active(st: FenceState) -> bool:
    return not st.problems and not st.note


def switch(session, states: dict[int, FenceState], setting: FenceSetting, *, timeout_s: float = 5.0,
           **connect) -> dict[int, FenceState]:
    """Once the fences are on board: ``FENCE_TYPE`` and ``FENCE_ACTION``, then ``FENCE_ENABLE``
    written (each confirmed by its echo), then all three read back in a fresh round; a value
    read back other than the one written is a problem of that vehicle."""
    todo = {s: st for s, st in states.items() if _active(st)}
    if not todo:
        return states
    with session_for(session, list(todo), **connect) as ses:
        infos = {s: st.info for s, st in todo.items()}
        want = {s: _wanted(setting, st.kind) for s, st in todo.items()}
        for keys in (("type", "action"), ("enable",)):
            writes = {s: {k: w[k] for k in keys if k in w} for s, w in want.items()}
            writes = {s: w for s, w in writes.items() if w}
            for p in write_params(ses, list(writes), infos, writes, timeout_s=timeout_s) if writes else ():
                todo[p.sysid].problems.append(p)
        back = read_vehicles(ses, list(todo), timeout_s=timeout_s, names=NAMES)
    for s, st in todo.items():
        st.after = dict(back[s].params)
        for k, v in want[s].items():
            got = st.after.get(k)
            if got is None or abs(got - v) > 1e-6:
                pid = NAMES[k][0][0]
                st.problems.append(Problem(s, pid, f"{pid} written {v:g} but read back "
                                           f"{'nothing' if got is None else f'{got:g}'}", got, v))
    return states
