"""What each vehicle of a MockFleet is: its sysid, personality (autopilot, vehicle type, timers),
boot parameters and home, resolved and checked from MockFleet's keywords before any thread
starts (a bad value fails in the caller, naming it).
"""
from __future__ import annotations

from collections.abc import Mapping

import pymap3d

from .endpoint import LOCALHOST
from .params import ParamServer
from .personality import Personality, get_personality, with_vehicle
from .wind import Wind

#: Default home of vehicle 1 (deg, deg, m AMSL); vehicle k sits 20 m * (k - 1) east of it.
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
#: The system IDs a vehicle may have.
SYSID_RANGE = range(1, 255)


def default_home(sysid: int) -> tuple[float, float, float]:
    """Home of vehicle ``sysid`` when none is given: 20 m per sysid east of DEFAULT_HOME."""
    lat, lon, _ = pymap3d.enu2geodetic(20.0 * (sysid - 1), 0.0, 0.0, *DEFAULT_HOME)
    return float(lat), float(lon), DEFAULT_HOME[2]


def check_sysids(sysids) -> tuple[int, ...]:
    """``sysids`` as distinct ints in 1..254 (ValueError otherwise)."""
    out = tuple(int(s) for s in sysids)
    if not out or len(set(out)) != len(out):
        raise ValueError(f"sysids must be distinct, got {sysids!r}")
    for s in out:
        if s not in SYSID_RANGE:
            raise ValueError(f"sysid {s} outside 1..254")
    return out


def personalities(sysids, personality, vehicle, **timers) -> dict[int, Personality]:
    """{sysid: Personality}: ``personality`` a name, a Personality or a mapping sysid -> one;
    ``vehicle`` "plane" / "copter" / None or a mapping; ``timers`` (re_request_s, stall_s,
    boot_no_space_s, telemetry_on_request) override the personality's where not None."""
    out = {}
    for s in sysids:
        p = personality.get(s, "ardupilot") if isinstance(personality, Mapping) else personality
        p = get_personality(p) if isinstance(p, str) else p
        kind = vehicle.get(s) if isinstance(vehicle, Mapping) else vehicle
        p = with_vehicle(p, kind) if p.is_ardupilot or kind not in (None, "plane") else p
        out[s] = p.updated(**timers)
    return out


def boot_params(sysids, params, pers: dict[int, Personality]) -> dict[int, dict]:
    """{sysid: {name: value}} from ``params`` ({name: value} for all, or a mapping sysid ->
    {name: value}); unknown names and parameters for a PX4 vehicle fail here, not in the thread."""
    params = dict(params or {})
    if params and all(isinstance(k, int) for k in params):
        out = {s: dict(params.get(s, {})) for s in sysids}
    else:
        out = {s: dict(params) for s in sysids}
    for s in sysids:
        if out[s]:
            if not pers[s].is_ardupilot:
                raise ValueError(f"vehicle {s}: parameters are served by ArduPilot mock "
                                 "vehicles only")
            ParamServer(pers[s].vehicle, s, lambda msg: None, out[s])
    return out


def vehicle_homes(sysids, homes) -> dict[int, tuple]:
    """{sysid: (lat_deg, lon_deg, alt_amsl_m)}: the given ones, else :func:`default_home`."""
    homes = dict(homes or {})
    return {s: tuple(homes.get(s, default_home(s))) for s in sysids}


def describe_endpoints(endpoints, pers: dict[int, Personality]) -> str:
    """One line per distinct endpoint: its port, its vehicles and how to connect."""
    lines, seen = [], set()
    for ep in endpoints:
        if id(ep) in seen:
            continue
        seen.add(id(ep))
        names = ", ".join(f"{v} ({_label(pers[v])})" for v in ep.vehicles)
        lines.append(f"udp {LOCALHOST}:{ep.port}  vehicles {names}  "
                     f"connect with udpout:{LOCALHOST}:{ep.port}")
    return "\n".join(lines)


def _label(p: Personality) -> str:
    return f"ardupilot {p.vehicle}" if p.is_ardupilot else p.name


def vehicle_winds(sysids, wind) -> dict[int, Wind]:
    """{sysid: Wind}: ``wind`` for every vehicle (a Wind, its text, a mapping of its fields or
    None for calm), or a mapping sysid -> one of those (the others calm)."""
    if isinstance(wind, Mapping) and wind and all(isinstance(k, int) for k in wind):
        unknown = sorted(set(wind) - set(sysids))
        if unknown:
            raise ValueError(f"wind for sysid {unknown[0]}, not one of the fleet's {list(sysids)}")
        return {s: Wind.of(wind.get(s)) for s in sysids}
    w = Wind.of(dict(wind) if isinstance(wind, Mapping) else wind)
    return {s: w for s in sysids}
