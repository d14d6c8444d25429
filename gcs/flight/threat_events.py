"""What happened at each threat's ``known_s`` of a flight (:class:`ReplanEvent`) and each
vehicle's swap in it (:class:`SwapRecord`), as :mod:`gcs.flight.dynamic` records them and the
replay reports them (times: vehicle seconds since each one's start, wall seconds)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["ReplanEvent", "SwapRecord"]


@dataclass
class SwapRecord:
    """One vehicle's swap: vehicle time at its end (s since start), wall s it took, result."""

    sysid: int
    ok: bool
    t_s: float | None
    wall_s: float
    message: str
    hold: bool = False
    pos_km: tuple[float, float, float] | None = None  # where the vehicle was when its swap ended
    attempts: int = 1


@dataclass
class ReplanEvent:
    """What happened at one ``known_s`` (see :meth:`to_dict`)."""

    known_s: float
    threats: list[str]
    t_s: float = math.nan          # the (predicted) time the re-plan started from
    cpu_s: float = 0.0
    replan_wall_s: float = 0.0
    attempts: int = 0
    message: str = ""
    success: bool = False
    replanned: list[int] = field(default_factory=list)
    holds: dict = field(default_factory=dict)        # {sysid: Hold}
    swaps: list[SwapRecord] = field(default_factory=list)
    reaction_s: float | None = None
    reaction_wall_s: float | None = None
    arrival_spread_s: float = math.nan
    old_paths: dict = field(default_factory=dict)    # {sysid: path_km before}
    new_paths: dict = field(default_factory=dict)    # {sysid: path_km after}

    def to_dict(self) -> dict:
        n = lambda x: None if x is None or not math.isfinite(x) else round(float(x), 3)  # noqa: E731
        return {"known_s": self.known_s, "threats": self.threats, "t_s": n(self.t_s), "cpu_s": n(self.cpu_s),
                "replan_wall_s": n(self.replan_wall_s), "attempts": self.attempts, "message": self.message,
                "success": self.success, "replanned": self.replanned,
                "holds": {str(s): {"x_km": h.x_km, "y_km": h.y_km, "z_km": h.z_km, "radius_km": h.radius_km,
                                   "reason": h.reason} for s, h in self.holds.items()},
                "swaps": [{"sysid": w.sysid, "ok": w.ok, "t_s": n(w.t_s), "wall_s": n(w.wall_s),
                           "message": w.message, "hold": w.hold, "attempts": w.attempts} for w in self.swaps],
                "reaction_s": n(self.reaction_s), "reaction_wall_s": n(self.reaction_wall_s),
                "arrival_spread_s": n(self.arrival_spread_s)}
