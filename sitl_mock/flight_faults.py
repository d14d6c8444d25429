"""Faults in flight of one mock vehicle, in its simulated time: slowed and stalled.

* slow: its top speed lowered to ``max_speed_m_s`` (a plane's airspeed, not below AIRSPEED_MIN;
  a copter's speed over the ground and through the air) for ``for_s`` simulated seconds (None:
  until lifted), :meth:`sitl_mock.speeds.SpeedRules.slow`;
* stall: it loiters where it is (a plane circles, a copter hovers) for ``for_s`` simulated
  seconds, then goes on with its mission, :attr:`sitl_mock.flight.Flight.hold`.

Neither changes the mode, the current item or anything the vehicle reports but its motion: the
ground sees it only in the telemetry, as it would a vehicle held up by a real fault.  A fault
acts at once, or ``after_arm_s`` simulated seconds after the vehicle arms (``sitl-mock
--slow`` / ``--stall``; a stall waits until the vehicle is in the air).  A reboot ends the
running ones; scheduled ones stay for the next arming.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

KINDS = ("slow", "stall")


def _seconds(name: str, v, allow_none: bool) -> float | None:
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a finite number of seconds > 0, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class FlightFault:
    """One fault: ``kind`` "slow" (``max_speed_m_s``, m/s) or "stall", lasting ``for_s``
    simulated seconds (slow: None = until lifted), at once (``after_arm_s`` None) or that many
    simulated seconds after the vehicle arms."""

    kind: str
    for_s: float | None
    max_speed_m_s: float | None = None
    after_arm_s: float | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"a flight fault is 'slow' or 'stall', got {self.kind!r}")
        _seconds("a fault's duration", self.for_s, allow_none=self.kind == "slow")
        if self.after_arm_s is not None and not (math.isfinite(self.after_arm_s)
                                                 and self.after_arm_s >= 0):
            raise ValueError(f"a fault's time after arming must be a finite number of seconds >= 0, "
                             f"got {self.after_arm_s!r}")
        if self.kind == "slow":
            v = self.max_speed_m_s
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"a slowed vehicle's top speed must be a finite number > 0 m/s, got {v!r}")

    def describe(self) -> str:
        """One line: ``slowed to 12 m/s for 180 s, 60 s after arming``."""
        how = (f"slowed to {self.max_speed_m_s:g} m/s" if self.kind == "slow" else "held where it is")
        how += " until lifted" if self.for_s is None else f" for {self.for_s:g} s"
        return how + ("" if self.after_arm_s is None else f", {self.after_arm_s:g} s after arming")


class FlightFaults:
    """The flight faults of ``vehicle`` (its flight, armed, sim_s): scheduled and running."""

    def __init__(self, vehicle):
        self.v = vehicle
        self.pending: list[FlightFault] = []
        self.slow_left_s: float | None = None  # running slow fault: seconds to go (inf: until lifted)
        self._armed_at_s: float | None = None

    def reset(self) -> None:
        """The vehicle rebooted: running faults end, scheduled ones stay."""
        self.slow_left_s = None
        self._armed_at_s = None

    def add(self, fault: FlightFault) -> None:
        """Act now (``after_arm_s`` None) or schedule ``fault``.  A slow below a plane's minimum
        airspeed and a stall of a vehicle on the ground fail here (ValueError)."""
        f = self.v.flight
        if fault.kind == "slow":
            f.speeds.check_cap(f.params, fault.max_speed_m_s)
        if fault.after_arm_s is not None:
            self.pending.append(fault)
        else:
            self._start(fault)

    def lift_slow(self) -> None:
        """End a slow fault now."""
        self.v.flight.speeds.slow(self.v.flight.params, None)
        self.slow_left_s = None

    def _start(self, fault: FlightFault) -> None:
        f = self.v.flight
        if fault.kind == "slow":
            f.speeds.slow(f.params, fault.max_speed_m_s)
            self.slow_left_s = math.inf if fault.for_s is None else fault.for_s
        else:
            if not f.body.airborne:
                raise ValueError("only a vehicle in the air can be held (stall)")
            f.hold = f.here_orbit(fault.for_s)

    def step(self, dt: float) -> None:
        """``dt`` simulated seconds passed: count the running slow down, start what is due."""
        v = self.v
        if self.slow_left_s is not None:
            self.slow_left_s -= dt
            if self.slow_left_s <= 1e-9:
                self.lift_slow()
        if not self.pending:
            return
        if not v.armed:
            self._armed_at_s = None
            return
        if self._armed_at_s is None:
            self._armed_at_s = v.sim_s
        since = v.sim_s - self._armed_at_s
        for fault in list(self.pending):
            if since + 1e-9 >= fault.after_arm_s and (fault.kind == "slow" or v.flight.body.airborne):
                self.pending.remove(fault)
                self._start(fault)
