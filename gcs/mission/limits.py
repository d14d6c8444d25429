"""The flight-limit checks of a built mission, judged on what the vehicle will fly.

:func:`check_mission` reads the positions back from the encoded items (degE7 and the altitude in
its frame, :func:`gcs.mission.geodesy.item_local_km`) and checks item count, speeds, altitudes
(z_max, terrain + clearance), every leg sampled every ``sample_m`` metres, climb rates, a plane's
climb-out, the loiter circle, turns (eq. 18), segment lengths (eq. 17) and whether the turn radius
fits the legs.  Each violation is a :class:`Problem`; :mod:`gcs.mission.build` raises them as
``MissionError``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dialect import MAV
from .encoding import command_name, turn_radius_m
from .geodesy import ground_km, home_z_km, item_local_km

_SEGMENT_SLACK_KM = 5e-5  # 5 cm: the degE7 rounding (about 1 cm) of the items' positions


@dataclass(frozen=True)
class Problem:
    """One violated limit: ``message`` (one line naming vehicle, item and limit), the item ``seq``
    (None for the whole mission) and the short ``limit`` key (``z_max``, ``clearance``, ``turn`` ...)."""

    message: str
    seq: int | None
    limit: str


@dataclass
class _Ctx:
    """What every check reads: the items, their local positions (km), the vehicle and its speed."""

    steps: list
    items: list
    vp: object
    vehicle: object
    scenario: object
    sample_m: float
    tol_km: float
    home_z: float
    speed: float
    radius: float
    pos: dict = field(default_factory=dict)
    probs: list = field(default_factory=list)

    def fail(self, seq, limit, text):
        where = f"item {seq} ({command_name(self.items[seq].command)})" if seq is not None else "mission"
        self.probs.append(Problem(f"vehicle {self.vp.sysid}: {where}: {text}", seq, limit))

    def amsl(self, z_km):
        return self.scenario.origin.alt_m + 1000.0 * z_km

    def seqs(self, *kinds):
        return [it.seq for s, it in zip(self.steps, self.items) if s.kind in kinds]


def check_mission(steps, items, vp, vehicle, scenario, sample_m, tolerance_m) -> list[Problem]:
    """Every limit violation of the mission ``items`` (built from ``steps``) of plan ``vp``.

    ``sample_m``: spacing (m) of the samples along legs and the loiter circle; ``tolerance_m``:
    slack (m) of the altitude checks.
    """
    speed = float(vp.speed_m_s)
    radius = turn_radius_m(speed, vehicle.max_bank_deg) if math.isfinite(speed) and speed > 0 else 0.0
    c = _Ctx(steps, items, vp, vehicle, scenario, sample_m, tolerance_m / 1000.0,
             home_z_km(vp, scenario, tolerance_m), speed, radius)
    # positions as the vehicle will read them back from the items
    for s, it in zip(steps, items):
        if s.pos_km is not None:
            c.pos[it.seq] = np.array(item_local_km(it, scenario, c.home_z))
    _check_count_and_speed(c)
    _check_item_altitudes(c)
    # the cruise legs: take-off top and waypoints in flight order (climb and descent legs are vertical)
    chain = c.seqs("takeoff", "waypoint")
    for a, b in zip(chain, chain[1:]):
        _check_leg(c, a, b, terrain_frame=items[chain[0]].frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
    to = next(iter(c.seqs("takeoff")), None)
    if vehicle.type == "plane" and to is not None:
        _check_climb_out(c, to, chain)
    _check_loiter(c)
    theta = _check_turns(c, chain)
    _check_turn_radius(c, chain, theta)
    return c.probs


def _check_count_and_speed(c: _Ctx) -> None:
    ms, vehicle = c.scenario.mission, c.vehicle
    if len(c.items) > ms.max_items:
        c.fail(ms.max_items, "max_items",
               f"the mission has {len(c.items)} items, more than [mission] max_items = {ms.max_items}")
    for it in c.items:
        if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED:
            v = it.param2
            if not (math.isfinite(v) and vehicle.min_speed_m_s - 1e-4 <= v <= vehicle.max_speed_m_s + 1e-4):
                c.fail(it.seq, "speed", f"speed {v:.2f} m/s is outside the vehicle's limits [min_speed_m_s, "
                       f"max_speed_m_s] = [{vehicle.min_speed_m_s}, {vehicle.max_speed_m_s}] m/s")


def _check_item_altitudes(c: _Ctx) -> None:
    """z_max and terrain + clearance at every airborne item."""
    cons, zmax = c.scenario.constraints, c.scenario.airspace.z_max_km
    for seq in c.seqs("takeoff", "waypoint", "loiter", "hold"):
        x, y, z = c.pos[seq]
        g = ground_km(c.scenario, x, y)
        at = f"at ({x:.3f}, {y:.3f}) km"
        if z > zmax + c.tol_km:
            c.fail(seq, "z_max", f"altitude {c.amsl(z):.1f} m AMSL {at} is above z_max {c.amsl(zmax):.1f} m AMSL "
                   f"(limit: [airspace] z_max_km = {zmax})")
        if z < g + cons.clearance_km - c.tol_km:
            c.fail(seq, "clearance", f"altitude {c.amsl(z):.1f} m AMSL {at} is "
                   f"{1000 * (g + cons.clearance_km - z):.1f} m below terrain {c.amsl(g):.1f} m + clearance "
                   f"{1000 * cons.clearance_km:.0f} m (limit: [constraints] clearance_km = {cons.clearance_km})")


def _check_leg(c: _Ctx, a: int, b: int, *, terrain_frame: bool) -> None:
    """Length (eq. 17), climb rate at the commanded speed, and the sampled profile of leg a -> b."""
    cons, vehicle, speed = c.scenario.constraints, c.vehicle, c.speed
    pa, pb = c.pos[a], c.pos[b]
    leg = f"leg item {a} -> {b}"
    length = float(np.linalg.norm(pb - pa))
    if length <= 1e-9:
        c.fail(b, "segment", f"{leg} has zero length (the items coincide)")
        return
    if length > cons.max_segment_km + _SEGMENT_SLACK_KM:
        c.fail(b, "segment", f"{leg} is {length:.3f} km long, more than max_segment_km = {cons.max_segment_km} "
               "(eq. 17)")
    horiz_m = 1000.0 * math.hypot(*(pb[:2] - pa[:2]))
    climb_m = 1000.0 * abs(float(pb[2] - pa[2]))
    if horiz_m > 1e-6 and math.isfinite(speed) and speed > 0:
        # at the commanded ground speed the vehicle must climb or sink this leg within its limit
        rate = climb_m / horiz_m * speed
        up = pb[2] >= pa[2]
        lim, key = (vehicle.max_climb_m_s, "max_climb_m_s") if up else (vehicle.max_descent_m_s, "max_descent_m_s")
        if rate > lim + 1e-6:
            c.fail(b, "climb", f"{leg} {'climbs' if up else 'sinks'} {climb_m:.0f} m over {horiz_m:.0f} m: "
                   f"{rate:.1f} m/s at {speed:.1f} m/s, more than {key} = {lim}")
    n = max(2, int(math.ceil(horiz_m / c.sample_m)) + 1)
    t = np.linspace(0.0, 1.0, n)
    xs = pa[0] + t * (pb[0] - pa[0])
    ys = pa[1] + t * (pb[1] - pa[1])
    g = np.asarray(c.scenario.terrain.height_km(xs, ys), float)
    if terrain_frame:  # the firmware holds a linearly varying height above the terrain
        ha, hb = c.items[a].z / 1000.0, c.items[b].z / 1000.0
        zs = g + ha + t * (hb - ha)
    else:
        zs = pa[2] + t * (pb[2] - pa[2])
    _profile(c, b, leg, xs, ys, zs, g, t * length)


def _check_climb_out(c: _Ctx, to: int, chain: list[int]) -> None:
    """A plane's take-off (item ``to``): it climbs along its heading (the first leg's) at
    ``max_climb_m_s`` and the plan's speed (m/s), so the climb must end, with room for a turn of
    the turn radius, within the first leg, and stay above the terrain on the way up."""
    nxt = next((s for s in chain if s != to), None)
    speed, vehicle, radius = c.speed, c.vehicle, c.radius
    if nxt is None or not (math.isfinite(speed) and speed > 0):
        return
    home = np.array([c.pos[to][0], c.pos[to][1], c.home_z])
    climb_m = 1000.0 * float(c.pos[to][2] - home[2])
    need_m = max(climb_m, 0.0) / vehicle.max_climb_m_s * speed
    d = c.pos[nxt][:2] - c.pos[to][:2]
    leg_m = 1000.0 * float(np.hypot(*d))
    if need_m + radius > leg_m + 1e-6:
        c.fail(to, "takeoff", f"a plane climbs out along its first leg: {climb_m:.0f} m at max_climb_m_s = "
               f"{vehicle.max_climb_m_s} and {speed:.1f} m/s takes {need_m:.0f} m + turn radius {radius:.0f} m, "
               f"but the first leg (to item {nxt}) is {leg_m:.0f} m long")
        return
    n = max(2, int(math.ceil(need_m / 10.0)) + 1)
    t = np.linspace(0.0, 1.0, n)
    u = d / max(np.hypot(*d), 1e-12)
    xs = c.pos[to][0] + u[0] * t * need_m / 1000.0
    ys = c.pos[to][1] + u[1] * t * need_m / 1000.0
    zs = home[2] + t * climb_m / 1000.0
    g = np.asarray(c.scenario.terrain.height_km(xs, ys), float)
    j = int(np.argmax(g - zs))
    if g[j] - zs[j] > c.tol_km:
        c.fail(to, "takeoff", f"the climb-out along the first leg meets the terrain {t[j] * need_m:.0f} m "
               f"from the start: altitude {c.amsl(zs[j]):.1f} m AMSL under terrain {c.amsl(g[j]):.1f} m")


def _check_loiter(c: _Ctx) -> None:
    """The loiter circle (param3 = radius m) sampled every ``sample_m`` metres."""
    lo = next(iter(c.seqs("loiter")), None)
    loiter_m = c.items[lo].param3 if lo is not None else 0.0
    if lo is None or loiter_m <= 0:
        return
    cx, cy, cz = c.pos[lo]
    r_km = loiter_m / 1000.0
    n = max(36, int(math.ceil(2 * math.pi * loiter_m / c.sample_m)))
    ang = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    xs = cx + r_km * np.sin(ang)
    ys = cy + r_km * np.cos(ang)
    g = np.asarray(c.scenario.terrain.height_km(xs, ys), float)
    item = c.items[lo]
    zs = g + item.z / 1000.0 if item.frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT else np.full(n, cz)
    _profile(c, lo, f"loiter circle of radius {loiter_m:.0f} m", xs, ys, zs, g, None)


def _check_turns(c: _Ctx, chain: list[int]) -> dict[int, float]:
    """Turn angles (deg, eq. 18) at the chain's inner items; the take-off top is exempt (its
    incoming leg is the vertical climb).  Returns the angle at every chain item."""
    kinds = {it.seq: s.kind for s, it in zip(c.steps, c.items)}
    max_turn = c.scenario.constraints.max_turn_deg
    theta = {seq: 0.0 for seq in chain}
    for i in range(1, len(chain) - 1):
        prev, here, nxt = chain[i - 1], chain[i], chain[i + 1]
        u = c.pos[here] - c.pos[prev]
        w = c.pos[nxt] - c.pos[here]
        nu, nw = np.linalg.norm(u), np.linalg.norm(w)
        if nu <= 1e-9 or nw <= 1e-9 or kinds[here] == "takeoff":
            continue
        ang = math.degrees(math.acos(float(np.clip(np.dot(u, w) / (nu * nw), -1.0, 1.0))))
        theta[here] = ang
        if ang > max_turn + 1e-6:
            c.fail(here, "turn", f"turn of {ang:.1f} deg between legs item {prev} -> {here} -> {nxt} is more "
                   f"than max_turn_deg = {max_turn} (eq. 18)")
    return theta


def _check_turn_radius(c: _Ctx, chain: list[int], theta: dict[int, float]) -> None:
    """Each leg must hold the turns at both its ends at the turn radius, and be longer than it."""
    radius, speed, bank = c.radius, c.speed, c.vehicle.max_bank_deg
    for a, b in zip(chain, chain[1:]):
        length_m = 1000.0 * float(np.linalg.norm(c.pos[b] - c.pos[a]))
        if length_m <= 1e-6:
            continue
        need = radius * (math.tan(math.radians(min(theta[a], 179.0)) / 2)
                         + math.tan(math.radians(min(theta[b], 179.0)) / 2))
        if need > length_m + 1e-6:
            c.fail(b, "turn_radius", f"leg item {a} -> {b} is {length_m:.1f} m long but the turns at its ends "
                   f"({theta[a]:.1f} and {theta[b]:.1f} deg) need {need:.1f} m at turn radius {radius:.1f} m "
                   f"(speed {speed:.1f} m/s, max_bank_deg = {bank})")
        elif length_m <= radius:
            c.fail(b, "turn_radius", f"leg item {a} -> {b} is {length_m:.1f} m long, not longer than the "
                   f"acceptance radius = turn radius {radius:.1f} m (speed {speed:.1f} m/s, max_bank_deg = {bank})")


def _profile(c: _Ctx, seq, what, xs, ys, zs, g, along_km) -> None:
    """Report the worst sample of a sampled leg/circle that breaks z_max or terrain + clearance."""
    zmax, clr = c.scenario.airspace.z_max_km, c.scenario.constraints.clearance_km

    def where(i):
        return (f"{along_km[i]:.3f} km along it, " if along_km is not None else "") + f"at ({xs[i]:.3f}, {ys[i]:.3f}) km"

    over = zs - zmax
    i = int(np.argmax(over))
    if over[i] > c.tol_km:
        c.fail(seq, "z_max", f"{what}: {where(i)} the altitude {c.amsl(zs[i]):.1f} m AMSL is above z_max "
               f"{c.amsl(zmax):.1f} m AMSL (limit: [airspace] z_max_km = {zmax})")
    under = g + clr - zs
    j = int(np.argmax(under))
    if under[j] > c.tol_km:
        c.fail(seq, "clearance", f"{what}: {where(j)} the altitude {c.amsl(zs[j]):.1f} m AMSL is "
               f"{1000 * under[j]:.1f} m below terrain {c.amsl(g[j]):.1f} m + clearance {1000 * clr:.0f} m "
               f"(limit: [constraints] clearance_km = {clr})")
