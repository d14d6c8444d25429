"""Separation watched in flight: every pair of vehicles' live distance against the required
d_ss(t) (eq. 2: D until T_lm, d after), a warning when a pair comes within it plus a margin, and
its end when the pair is apart again.

:class:`SeparationWatch` is pure: :meth:`~SeparationWatch.update` takes the vehicles' latest
:class:`gcs.flight.observer.VehicleState` and returns the :class:`gcs.flight.observer.FlightEvent`
that arise.  As the replay's separation check, a pair whose two vehicles have both arrived is no
longer watched (they circle or hover at their goals).  Distances km (3-D), times s (the fleet's
time: the latest of the vehicles' times since their start).
"""
from __future__ import annotations

import itertools
import math
from typing import Mapping

from .observer import EventKind, FlightEvent, VehicleState

CLEAR_HYSTERESIS_KM = 0.02  # a warned pair is clear once this much farther than the warning distance


class SeparationWatch:
    """Pairs closer than d_ss(t) + ``margin_km``: ``D_km`` until ``t_lm_s``, ``d_km`` after;
    ``armed_only``: a pair is watched only while both vehicles are armed (on the ground before
    their start they may stand close)."""

    def __init__(self, D_km: float, d_km: float, t_lm_s: float, margin_km: float = 0.0, *, armed_only: bool = False):
        self.D_km, self.d_km, self.t_lm_s, self.margin_km = D_km, d_km, t_lm_s, margin_km
        self.armed_only = armed_only
        self.warned: dict[tuple[int, int], float] = {}  # pair -> distance when warned (km)

    def required_km(self, t_s: float) -> float:
        """d_ss(t) (km)."""
        return self.D_km if t_s < self.t_lm_s else self.d_km

    def update(self, states: Mapping[int, VehicleState]) -> list[FlightEvent]:
        """The warnings and their ends since the last call, from each vehicle's latest state."""
        if not states:
            return []
        t = max(s.t_s for s in states.values())
        need = self.required_km(t) + self.margin_km
        out = []
        for a, b in itertools.combinations(sorted(states), 2):
            sa, sb = states[a], states[b]
            dist = math.dist((sa.x_km, sa.y_km, sa.z_km), (sb.x_km, sb.y_km, sb.z_km))
            pair = (a, b)
            watched = not (sa.arrived and sb.arrived) and (not self.armed_only or (sa.armed and sb.armed))
            if watched and pair not in self.warned and dist < need:
                self.warned[pair] = dist
                out.append(FlightEvent(EventKind.SEPARATION, t, self._text(a, b, dist, t), pair))
            elif pair in self.warned and (not watched or dist >= need + CLEAR_HYSTERESIS_KM):
                del self.warned[pair]
                why = f"{dist:.3f} km apart" if watched else "both at their goals" if sa.arrived and sb.arrived \
                    else "not both armed"
                out.append(FlightEvent(EventKind.SEPARATION_CLEAR, t, f"UAV {a} - UAV {b}: clear again ({why})", pair))
        return out

    def _text(self, a: int, b: int, dist: float, t: float) -> str:
        margin = f" + {1000 * self.margin_km:.0f} m warning margin" if self.margin_km else ""
        return (f"UAV {a} - UAV {b}: {dist:.3f} km apart at t = {t:.0f} s, "
                f"within d_ss {self.required_km(t):.3f} km{margin}")
