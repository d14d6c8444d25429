"""Where in the plan's time a joined vehicle is (:class:`gcs.flight.attach.Joining`): a vehicle
found flying its plan's mission has no start the ground station saw, so its track's t = 0 is put
where the plan says it should have started to be where it is: its time then minus the plan's time
at the nearest point of its planned positions (its path at its planned ground speeds, with its
start delay, :func:`planner.positions_at`).  A delay it had gathered before it
was joined is therefore not seen; the checks judge it from where it joined."""
from __future__ import annotations

import dataclasses

import numpy as np

from planner import positions_at

from ..flight.attach import Joining
from ..flight.landing import joined_in_flight  # noqa: F401  (gcs fly: the vehicles not uploaded again)
from ..mission.geodesy import latlon_e7_to_local

STEP_S = 0.5  # s between the planned positions compared


def planned_time_s(plan, scenario, sysid: int, position) -> float:
    """The plan's time (s since its start) at which vehicle ``sysid`` is nearest to ``position``
    (lat degE7, lon degE7, alt m AMSL); the first such time (a hold: its beginning)."""
    vp = plan.vehicle(sysid)
    t = np.arange(0.0, vp.arrival_s + vp.start_delay_s + STEP_S, STEP_S)
    p = positions_at(np.asarray(vp.path_km, float), vp.speed_m_s, t, vp.start_delay_s, vp.hold_vertex)
    x, y = latlon_e7_to_local(np.array([position[0]], np.int64), np.array([position[1]], np.int64), scenario.origin)
    here = np.array([x[0], y[0], (position[2] - scenario.origin.alt_m) / 1000.0])
    return float(t[int(np.argmin(np.linalg.norm(p - here, axis=1)))])


def with_start(join: Joining, plan, scenario) -> Joining:
    """``join`` with its ``start_s``: its time when found less the plan's time where it was."""
    if join.time_s is None or join.position is None:
        return join
    return dataclasses.replace(join, start_s=join.time_s - planned_time_s(plan, scenario, join.sysid, join.position))
