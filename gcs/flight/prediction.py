"""Where a flying vehicle will be when a re-plan around a threat takes effect, and the margin
that prediction needs (gcs.flight.dynamic, real vehicles: they fly on while the re-plan and the
swap take wall time).  km, s, m/s."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["MIN_LEAD_S", "MARGIN_KM", "STATE_ERROR_FRACTION", "advance_along", "grown_for_prediction"]

MIN_LEAD_S = 10.0             # planner.replan's default: the first leg keeps the course this long
MARGIN_KM = 0.1               # planner.replan's default margin from every threat's wall and top
# [choice] The along-track error of a state predicted ahead, as a fraction of the prediction: its
# ground speed changes (the schedule keeper, wind) and it cuts its path's corners.  A moving
# threat's radius grows by its speed times that error (10 % of 100 s at 8 m/s: 80 m).
STATE_ERROR_FRACTION = 0.1


def advance_along(pos, path, index: int, dist_km: float) -> tuple[np.ndarray, float, int]:
    """(point, course rad, next index) ``dist_km`` further from ``pos`` (km) along ``path`` from
    its vertex ``index`` on (horizontal distances; z interpolated); stops at the last vertex."""
    p = np.asarray(path, float)
    cur = np.asarray(pos, float)
    i = max(1, min(index, len(p) - 1))
    course = None
    left = dist_km
    while True:
        seg = p[i] - cur
        L = math.hypot(seg[0], seg[1])
        if L > 1e-9:
            course = math.atan2(seg[1], seg[0])
        if L >= left or i == len(p) - 1:
            u = 1.0 if L < 1e-9 else min(left / L, 1.0)
            return cur + u * seg, course, i
        left -= L
        cur = p[i]
        i += 1


def grown_for_prediction(threats, latency_s: float) -> list:
    """The threats as a re-plan from states predicted ``latency_s`` vehicle seconds ahead must
    avoid them: each moving one's radius grown by its speed times the predicted states' timing
    error (STATE_ERROR_FRACTION of the prediction), as its centre may be that much further on
    when the vehicle gets there; a static one as it is (the new path's geometry is flown
    whatever the timing)."""
    err_s = STATE_ERROR_FRACTION * max(latency_s, 0.0)
    return [dataclasses.replace(th, radius_km=th.radius_km + math.hypot(*th.velocity_km_s) * err_s)
            if th.moving and err_s > 0 else th for th in threats]


