"""The fence on a mock ArduPilot vehicle, enforced as ArduPilot enforces it.

From ``libraries/AC_Fence/AC_Fence.cpp``, ``AC_PolyFence_loader.cpp``, ``ArduCopter/fence.cpp``
and ``ArduPlane/fence.cpp`` (commit 2598e9d4, the build of ../shared/ardupilot), held to real
SITL by tests/sitl/test_contract_fence_flight.py:

* Which fences are on is worked out when ``FENCE_ENABLE`` changes (``FENCE_TYPE`` without the
  minimum altitude bit 8), and only then; a type needs its zones: bit 4 counts only with a stored
  MAV_MISSION_TYPE_FENCE.  Bits: 1 above ``FENCE_ALT_MAX`` (m over home), 2 farther than
  ``FENCE_RADIUS`` from home, 4 inside an exclusion circle or polygon or outside an inclusion one.
* Checked 25 times a simulated second on ArduCopter, 3 on ArduPlane, armed only; a *new* breach
  says "<fences> breached" (STATUSTEXT) and does ``FENCE_ACTION``: 0 nothing; 1 RTL; Copter 2
  LAND, 3 SmartRTL (the mock has none: RTL, as ArduCopter falls back to), 4 BRAKE; Plane 6 GUIDED
  to the fence's return point (else home).  A copter on the ground is disarmed instead; one more
  than 100 m past the fence lands.  "Fence breach cleared" once out of it (Copter).
* A guided destination (MAV_CMD_DO_REPOSITION) inside a fence is refused:
  :meth:`Fence.destination_ok`.
Not modelled: FENCE_MARGIN's notifications, FENCE_OPTIONS, FENCE_AUTOENABLE, the minimum altitude.
"""
from __future__ import annotations

import math

from ._mav import mavlink2 as m
from .items import FENCE, Item

TYPE_ALT_MAX, TYPE_CIRCLE, TYPE_ZONES, TYPE_ALT_MIN = 1, 2, 4, 8
#: FENCE_TYPE bit -> the name ArduPilot's messages give it (AC_Fence::get_fence_names)
NAMES = ((TYPE_ALT_MAX, "Max Alt"), (TYPE_CIRCLE, "Circle"), (TYPE_ZONES, "Polygon"), (TYPE_ALT_MIN, "Min Alt"))
CHECK_HZ = {"copter": 25.0, "plane": 3.0}
GIVE_UP_M = 100.0  # AC_FENCE_GIVE_UP_DISTANCE: a copter this far past the fence lands
#: FENCE_ACTION value (AC_Fence::Action, not a MAVLink number) -> the mode it changes to, by
#: vehicle (None: report only)
ON_BREACH = {"copter": {0: None, 1: "RTL", 2: "LAND", 3: "RTL", 4: "BRAKE"},
           "plane": {0: None, 1: "RTL", 6: "GUIDED", 7: "GUIDED", 8: "RTL"}}
_POLY = {m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: True, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: False}
_CIRCLE = {m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: True, m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: False}


def fence_names(mask: int) -> str:
    """"Polygon fence", "Max Alt and Circle fences" ... as ArduPilot writes them."""
    names = [n for bit, n in NAMES if mask & bit]
    text = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return text + (" fences" if len(names) > 1 else " fence")


def _inside(pts, e: float, n: float) -> bool:
    """Ray casting: is (e, n) inside the polygon ``pts`` [(e, n)]?"""
    inside = False
    for (e1, n1), (e2, n2) in zip(pts, pts[1:] + pts[:1]):
        if (n1 > n) != (n2 > n) and e < e1 + (n - n1) * (e2 - e1) / (n2 - n1):
            inside = not inside
    return inside


class Zones:
    """A stored fence in the local frame: circles (e, n, r, inclusion) and polygons ([(e, n)],
    inclusion), and the return point (e, n) or None."""

    def __init__(self, items: list[Item], to_local):
        self.circles, self.polygons, self.ret = [], [], None
        run: list = []
        for it in items:
            e, n, _ = to_local(it.x * 1e-7, it.y * 1e-7)
            if it.command in _CIRCLE:
                self.circles.append((e, n, float(it.param1), _CIRCLE[it.command]))
            elif it.command in _POLY:
                run.append((e, n))
                if len(run) == int(it.param1):
                    self.polygons.append((run, _POLY[it.command]))
                    run = []
            elif it.command == m.MAV_CMD_NAV_FENCE_RETURN_POINT:
                self.ret = (e, n)

    def depth(self, e: float, n: float) -> float | None:
        """How far (m) inside an exclusion zone or outside an inclusion one the point is, or None
        when it is clear of them (AC_PolyFence_loader::breached); polygons count as 0 m."""
        for pts, incl in self.polygons:
            if _inside(pts, e, n) != incl:
                return 0.0
        for ce, cn, r, incl in self.circles:
            d = math.hypot(e - ce, n - cn)
            if (d > r) if incl else (d < r):
                return abs(d - r)
        return None


class Fence:
    """The fence of ``vehicle`` (its params, mission, flight, mode, armed, autopilot)."""

    def __init__(self, vehicle):
        self.v = vehicle
        self.enabled = 0  # the FENCE_TYPE bits switched on when FENCE_ENABLE last changed
        self.breaches = 0
        self._next_s = 0.0
        self._zones_of: tuple | None = None
        self._zones: Zones | None = None
        if vehicle.params is not None:  # as booted (a FENCE_ENABLE 1 at boot switches it on)
            self.on_param("FENCE_ENABLE", vehicle.params["FENCE_ENABLE"])

    def on_param(self, name: str, value: float) -> None:
        """FENCE_ENABLE changed: the enabled fences follow (AC_Fence::update)."""
        if name == "FENCE_ENABLE":
            self.enabled = int(self.v.params["FENCE_TYPE"]) & ~TYPE_ALT_MIN if value else 0
            if not value:
                self.breaches = 0

    def zones(self) -> Zones | None:
        items = tuple(self.v.mission.store[FENCE])
        if not items:
            return None
        if items != self._zones_of:
            body = self.v.flight.body
            self._zones_of = items
            self._zones = Zones(list(items), lambda lat, lon: body.to_local(lat, lon, body.home[2]))
        return self._zones

    def _on(self) -> int:
        """The enabled fences that are present (AC_Fence::get_enabled_fences)."""
        present = TYPE_ALT_MAX | TYPE_CIRCLE | (TYPE_ZONES if self.v.mission.store[FENCE] else 0)
        return self.enabled & int(self.v.params["FENCE_TYPE"]) & present

    def breached(self, e: float, n: float, u: float) -> tuple[int, float]:
        """(bitmask of the fences breached at local (e, n, u), the largest distance past one)."""
        on, p = self._on(), self.v.params
        mask, past = 0, 0.0
        if on & TYPE_ALT_MAX and u > p["FENCE_ALT_MAX"]:
            mask, past = mask | TYPE_ALT_MAX, max(past, u - p["FENCE_ALT_MAX"])
        if on & TYPE_CIRCLE and math.hypot(e, n) > p["FENCE_RADIUS"]:
            mask, past = mask | TYPE_CIRCLE, max(past, math.hypot(e, n) - p["FENCE_RADIUS"])
        z = self.zones() if on & TYPE_ZONES else None
        d = z.depth(e, n) if z is not None else None
        if d is not None:
            mask, past = mask | TYPE_ZONES, max(past, d)
        return mask, past

    def destination_ok(self, lat: float, lon: float, rel_alt_m: float) -> bool:
        """False when a guided destination lies past an enabled fence
        (AC_Fence::check_destination_within_fence)."""
        if not self.enabled:
            return True
        body = self.v.flight.body
        e, n, _ = body.to_local(lat, lon, body.home[2])
        return self.breached(e, n, rel_alt_m)[0] == 0

    def step(self, sim_s: float) -> None:
        """The fence check at its rate (simulated seconds): a new breach's message and action."""
        v = self.v
        if not self.enabled or sim_s < self._next_s:
            return
        self._next_s = sim_s + 1.0 / CHECK_HZ[v.flight.params.kind]
        b = v.flight.body
        mask, past = self.breached(b.e, b.n, b.u)
        new, was = mask & ~self.breaches, self.breaches
        self.breaches = mask
        if not v.armed:
            return
        if was and not mask and v.flight.params.kind == "copter" and b.airborne:
            v.statustext(m.MAV_SEVERITY_NOTICE, "Fence breach cleared")
        if new:
            self._act(new, past)

    def _act(self, new: int, past: float) -> None:
        v = self.v
        kind = v.flight.params.kind
        b = v.flight.body
        if kind == "copter" and not b.airborne:
            action = int(v.params["FENCE_ACTION"])
            if action:
                v.autopilot.disarm(0.0)
            return
        v.statustext(m.MAV_SEVERITY_NOTICE, f"{fence_names(new)} breached")
        mode = ON_BREACH[kind].get(int(v.params["FENCE_ACTION"]))
        if mode is None:
            return
        if kind == "copter" and past > GIVE_UP_M:
            mode = "LAND"
        if mode == "GUIDED":
            z = self.zones()
            e, n = z.ret if z is not None and z.ret is not None else (0.0, 0.0)
            v.autopilot.guided_to(e, n, b.u)
        else:
            v.autopilot.set_mode(mode)
