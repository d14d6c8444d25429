"""The vehicle limit check of a fleet (``gcs upload / fly / replay``): every vehicle's type and
limit parameters read in one parallel round (:func:`gcs.link.params.read_vehicles`), each mission
checked against them (:mod:`gcs.link.vehicle_limits`), and with ``set_params`` the parameters
that make it fit written and confirmed (:func:`gcs.link.params.write_params`)."""
from __future__ import annotations

from typing import Mapping

from ..mission.items import Mission
from .params import read_vehicles, write_params
from .session import session_for
from .vehicle_limits import Problem, check_fit, mission_needs, param_changes

__all__ = ["check_vehicles"]


def check_vehicles(session, missions: Mapping[int, Mission], scenario=None, *, set_params: bool = False,
                   timeout_s: float = 5.0, infos: dict | None = None, **connect) -> list[Problem]:
    """Read every vehicle's type and limits (one parallel round) and check its mission; with
    ``set_params`` write the parameters that make it fit (each confirmed by its PARAM_VALUE
    echo).  Returns the problems left (empty: every vehicle can fly its mission as planned).

    ``session``: a :class:`~gcs.link.session.Session`, or a URL, pymavlink connection or Link, a
    list (one per vehicle in the order of ``missions``) or a dict {sysid: ...} (``connect``: the
    keyword arguments of :func:`gcs.link.session.open_session` for those).  ``scenario``
    (optional) gives each vehicle's type; without it the type is the mission's (its
    DO_CHANGE_SPEED speed type).  ``infos``, when
    given, is filled with the :class:`VehicleInfo` read (and updated after writes).
    """
    kinds = {}
    if scenario is not None:
        for v in scenario.vehicles:
            kinds[v.sysid] = v.type
    needs = {s: mission_needs(m, kinds.get(s)) for s, m in missions.items()}
    with session_for(session, list(missions), **connect) as ses:
        return _check(ses, missions, needs, set_params, timeout_s, infos)


def _check(session, missions, needs, set_params: bool, timeout_s: float, infos) -> list[Problem]:
    read = read_vehicles(session, list(missions), timeout_s=timeout_s)
    if infos is not None:
        infos.update(read)
    problems: list[Problem] = []
    writes: dict[int, dict[str, float]] = {}
    for s in missions:
        if not set_params:
            problems += check_fit(read[s], needs[s])
            continue
        changes, left = param_changes(read[s], needs[s])
        problems += left
        if changes and not left:
            writes[s] = changes
    if writes:
        problems += write_params(session, list(missions), read, writes, timeout_s=timeout_s)
        for s in writes:
            problems += check_fit(read[s], needs[s])
    return problems
