"""The vehicle side of the MAVLink parameter protocol, with ArduPilot's real defaults.

Tables: the parameters that limit flight and missions, with the names, default values and
MAV_PARAM_TYPE that real ArduCopter / ArduPlane SITL report (this repository's
../shared/ardupilot build, V4.7.0-dev, read with PARAM_REQUEST_READ after booting with the
frame's default parameter file: copter.parm / plane.parm).  Units are ArduPilot's own: Copter
speeds in cm/s, ANGLE_MAX in centidegrees; Plane airspeeds in m/s, ROLL_LIMIT_DEG in degrees.

Protocol as the real firmware answers it (observed):

* PARAM_REQUEST_READ by name -> PARAM_VALUE with param_index 65535; by index -> the parameter
  at that index with its index; an unknown name or index gets no answer at all.
* PARAM_REQUEST_LIST -> every parameter once, in index order, with its index and the count.
* PARAM_SET of a known name -> PARAM_VALUE echo (index 65535); integer types are rounded and
  truncated and clamped to their type's range; an unknown name gets no answer.

PX4 vehicles have no table here (the PX4 mock does not serve parameters).
"""
from __future__ import annotations

from typing import Callable

from ._mav import mavlink2 as m

I8, I16, I32, F32 = (m.MAV_PARAM_TYPE_INT8, m.MAV_PARAM_TYPE_INT16, m.MAV_PARAM_TYPE_INT32,
                     m.MAV_PARAM_TYPE_REAL32)
_RANGE = {I8: (-128, 127), I16: (-32768, 32767), I32: (-2**31, 2**31 - 1)}
#: PARAM_VALUE.param_index of an answer to a read by name or a set (as ArduPilot sends).
INDEX_BY_NAME = 65535

# (name, default, type): FORMAT_VERSION first (index 0 on the real vehicle too).
COPTER_PARAMS = (
    ("FORMAT_VERSION", 120, I16), ("MAV_SYSID", 1, I16), ("MAV_GCS_SYSID", 255, I16),
    ("ANGLE_MAX", 3000, I16),            # cdeg: lean angle limit, hence the top speed
    ("WPNAV_SPEED", 1000, F32),          # cm/s horizontal speed in AUTO
    ("WPNAV_SPEED_UP", 250, F32),        # cm/s climb
    ("WPNAV_SPEED_DN", 150, F32),        # cm/s descent
    ("WPNAV_ACCEL", 250, F32),           # cm/s/s
    ("WPNAV_ACCEL_Z", 100, F32),         # cm/s/s
    ("WPNAV_RADIUS", 200, F32),          # cm waypoint radius
    ("WPNAV_JERK", 1, F32),              # m/s/s/s
    ("LOIT_SPEED", 1250, F32), ("PILOT_SPEED_UP", 250, I16),
    ("LAND_SPEED", 50, I16),             # cm/s final descent
    ("LAND_SPEED_HIGH", 0, I16), ("RTL_ALT", 1500, I32), ("RTL_SPEED", 0, I16),
    ("WP_YAW_BEHAVIOR", 2, I8), ("WP_NAVALT_MIN", 0, F32), ("AUTO_OPTIONS", 0, I32),
    ("ARMING_CHECK", 1, I32), ("FS_GCS_ENABLE", 0, I8),
    ("MIS_TOTAL", 0, I16), ("MIS_RESTART", 0, I8), ("MIS_OPTIONS", 0, I16),
    ("FENCE_ENABLE", 0, I8), ("FENCE_TYPE", 7, I8), ("FENCE_ACTION", 1, I8),  # sitl_mock.fence
    ("FENCE_ALT_MAX", 100, F32), ("FENCE_RADIUS", 150, F32), ("FENCE_MARGIN", 2, F32),
)
PLANE_PARAMS = (
    ("FORMAT_VERSION", 13, I16), ("MAV_SYSID", 1, I16), ("MAV_GCS_SYSID", 255, I16),
    ("AIRSPEED_MIN", 10, I16),           # m/s
    ("AIRSPEED_MAX", 30, I16),           # m/s
    ("AIRSPEED_CRUISE", 22, F32),        # m/s
    ("AIRSPEED_STALL", 0, F32), ("ARSPD_USE", 1, I8),
    ("MIN_GROUNDSPEED", 0, F32),         # m/s; DO_CHANGE_SPEED ground speed sets it
    ("ROLL_LIMIT_DEG", 65, F32),         # deg bank limit
    ("PTCH_LIM_MAX_DEG", 25, F32), ("PTCH_LIM_MIN_DEG", -20, F32),
    ("TECS_CLMB_MAX", 5, F32),           # m/s
    ("TECS_SINK_MAX", 5, F32),           # m/s
    ("TECS_SINK_MIN", 2, F32), ("TECS_SPDWEIGHT", 1, F32),
    ("NAVL1_PERIOD", 15, F32), ("NAVL1_DAMPING", 0.75, F32),
    ("WP_LOITER_RAD", 80, I16),          # m
    ("WP_RADIUS", 50, I16),              # m
    ("WP_MAX_RADIUS", 0, I16), ("RTL_RADIUS", 0, I16),
    ("TKOFF_ALT", 50, I16), ("TKOFF_LVL_ALT", 10, I16), ("TKOFF_THR_MAX", 0, I8),
    ("THR_MAX", 100, I8), ("TRIM_THROTTLE", 50, I8),
    ("ARMING_CHECK", 1, I32), ("ARMING_REQUIRE", 1, I8),
    ("MIS_TOTAL", 0, I16), ("MIS_RESTART", 0, I8), ("MIS_OPTIONS", 0, I16),
    ("FENCE_ENABLE", 0, I8), ("FENCE_TYPE", 4, I8), ("FENCE_ACTION", 1, I8),
    ("FENCE_ALT_MAX", 100, F32), ("FENCE_RADIUS", 300, F32), ("FENCE_MARGIN", 2, F32),
)
TABLES = {"copter": COPTER_PARAMS, "plane": PLANE_PARAMS}


def coerce(value: float, ptype: int) -> float:
    """``value`` as a parameter of ``ptype`` holds it (integers truncated toward zero and
    clamped, as measured on SITL: ANGLE_MAX 4500.7 -> 4500)."""
    if ptype in _RANGE:
        lo, hi = _RANGE[ptype]
        return float(min(hi, max(lo, int(value))))  # truncated, as ArduPilot stores it
    return float(value)


class ParamServer:
    """Parameters of one vehicle: ``values`` {name: float}, answered over MAVLink.

    vehicle_type: "copter" or "plane"; sysid: written to MAV_SYSID; overrides: {name: value}
    applied at boot (unknown names: ValueError naming them); send: called with each message;
    on_change(name, value): after a PARAM_SET changed a value.
    """

    def __init__(self, vehicle_type: str, sysid: int, send: Callable, overrides=None,
                 on_change: Callable[[str, float], None] | None = None):
        table = TABLES[vehicle_type]
        self.names = [n for n, _, _ in table]
        self.types = {n: t for n, _, t in table}
        self.values = {n: float(v) for n, v, _ in table}
        self.values["MAV_SYSID"] = float(sysid)
        for name, value in dict(overrides or {}).items():
            if name not in self.values:
                raise ValueError(f"unknown {vehicle_type} parameter {name!r} "
                                 f"(known: {', '.join(self.names)})")
            self.values[name] = coerce(float(value), self.types[name])
        self._send = send
        self._on_change = on_change or (lambda n, v: None)
        self._live: dict[str, Callable[[], float]] = {}

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def live(self, name: str, read: Callable[[], float]) -> None:
        """Parameter ``name`` reports ``read()`` (the vehicle's own state, e.g. MIS_TOTAL),
        computed when it is read; a PARAM_SET of it is echoed with the value set."""
        self._live[name] = read

    def value(self, name: str) -> float:
        """The value a read of ``name`` reports."""
        read = self._live.get(name)
        return coerce(read(), self.types[name]) if read is not None else self.values[name]

    def set_local(self, name: str, value: float) -> None:
        """Change a value from inside the vehicle (e.g. MIS_TOTAL), without a message."""
        self.values[name] = coerce(value, self.types[name])

    def _value_msg(self, name: str, index: int, value: float | None = None):
        return m.MAVLink_param_value_message(name.encode(), self.value(name) if value is None else value,
                                             self.types[name], len(self.names), index)

    def handle(self, msg) -> bool:
        """Answer one PARAM_* message; True if it was one."""
        t = msg.get_type()
        if t == "PARAM_REQUEST_READ":
            name = _name(msg.param_id)
            if msg.param_index >= 0 and not name:
                if msg.param_index < len(self.names):
                    self._send(self._value_msg(self.names[msg.param_index], msg.param_index))
            elif name in self.values:
                self._send(self._value_msg(name, INDEX_BY_NAME))
        elif t == "PARAM_REQUEST_LIST":
            for i, name in enumerate(self.names):
                self._send(self._value_msg(name, i))
        elif t == "PARAM_SET":
            name = _name(msg.param_id)
            if name in self.values:
                self.values[name] = coerce(float(msg.param_value), self.types[name])
                self._on_change(name, self.values[name])
                self._send(self._value_msg(name, INDEX_BY_NAME, self.values[name]))
        else:
            return False
        return True


def _name(pid) -> str:
    if isinstance(pid, bytes):
        pid = pid.decode(errors="replace")
    return pid.split("\x00", 1)[0]
