"""The air around a mock vehicle: a steady wind with seeded turbulence and gusts, and a plane's
true-airspeed factor, as measured on ArduPilot SITL (bench/wind_bench.py,
bench/results/wind_bench.txt).

:class:`Wind` says what the air does (frozen, checked); :class:`WindField` is one vehicle's air
in simulated time, stepped with its flight:

* the steady wind blows ``speed_m_s`` from ``from_deg`` (degrees clockwise from north, where it
  comes from, as SITL's SIM_WIND_DIR); below ``full_alt_m`` above home it is weaker by
  sqrt(h / full_alt_m), as SITL's default wind profile (SIM_WIND_T 0, SIM_WIND_T_ALT 60 m);
* turbulence (``turbulence_m_s``, SIM_WIND_TURB's scale): on each horizontal axis an
  Ornstein-Uhlenbeck process, standard deviation ``TURB_SIGMA_PER_M_S * turbulence_m_s``,
  correlation time ``TURB_CORRELATION_S``;
* gusts (``gust_m_s``, not in SITL): "1 - cos" gusts along the wind (MIL-F-8785C's discrete
  gust shape), ``gust_length_s`` long, starting at exponentially distributed intervals of mean
  ``gust_every_s``, peak ``gust_m_s``;
* a vehicle's motion takes up the turbulence and gusts through a first-order lag of
  ``RESPONSE_S`` (its inertia and speed controller): the wind it drifts with is the steady wind
  plus the lagged gust (:attr:`WindField.drift`), and the part not yet taken up shows in its
  airspeed (:attr:`WindField.unfelt`).  Calm air costs nothing per step.

All randomness comes from one ``random.Random`` per vehicle (the fleet's seed and the sysid), so
a flight with the same seed repeats its gusts exactly.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, fields, replace

#: Turbulence: standard deviation per horizontal axis per m/s of ``turbulence_m_s``, and its
#: correlation time (s).  Fitted to ArduPlane SITL at SIM_WIND_TURB 1.5 on straight legs
#: (bench/results/wind_bench.txt: VFR_HUD airspeed s.d. 0.52-0.55 m/s, ground speed s.d.
#: 0.34-0.38 m/s): through the vehicle's lag RESPONSE_S the ground speed keeps the variance
#: share T_c / (T_c + RESPONSE_S) and the airspeed the rest, so sigma^2 = 0.35^2 + 0.53^2 and
#: T_c / RESPONSE_S = (0.35 / 0.53)^2.
TURB_SIGMA_PER_M_S = 0.42
TURB_CORRELATION_S = 0.87
#: How fast a vehicle's ground velocity takes up a change of the wind (s).
RESPONSE_S = 2.0
#: The same for a copter, whose position controller holds its ground track: fitted to ArduCopter
#: SITL's ground speed spread on the bench's legs at SIM_WIND_TURB 1.5 (s.d. 0.11-0.13 m/s
#: along a 30-90 s leg; a slow lag's wander shows only partly within one leg).
COPTER_RESPONSE_S = 6.0
#: Time constant of ArduPlane's wind estimate (the WIND message), s; it learns only in flight.
ESTIMATE_S = 5.0
#: A plane's true airspeed per equivalent airspeed, beyond the standard atmosphere's factor:
#: ArduPlane SITL flies 23.46 m/s (TAS, calm) at AIRSPEED_CRUISE 22 (VFR_HUD airspeed, EAS) at
#: 684 m AMSL where the 1976 standard atmosphere gives 1.0336: 23.46 / 22 / 1.0336 = 1.032.
SITL_TAS_GAIN = 1.032
#: The 1976 standard atmosphere below 11 km: sea-level temperature (K), lapse rate (K/m) and
#: the exponent g / (R lapse) - 1 of the density ratio.
ISA_T0_K, ISA_LAPSE_K_M = 288.15, 0.0065
ISA_DENSITY_EXP = 9.80665 / (287.053072 * ISA_LAPSE_K_M) - 1.0


def tas_per_eas(alt_amsl_m: float) -> float:
    """A plane's true airspeed per indicated (equivalent) airspeed at ``alt_amsl_m``: the
    standard atmosphere's sqrt(rho0 / rho) times :data:`SITL_TAS_GAIN`."""
    ratio = 1.0 - ISA_LAPSE_K_M * min(max(alt_amsl_m, -1000.0), 11000.0) / ISA_T0_K
    return SITL_TAS_GAIN / math.sqrt(ratio ** ISA_DENSITY_EXP)


#: The fields of a Wind as its messages name them.
LABELS = {"speed_m_s": "speed (m/s)", "from_deg": "direction (deg it blows from)",
          "turbulence_m_s": "turbulence (m/s)", "gust_m_s": "gust peak (m/s)",
          "gust_every_s": "gust interval (s)", "gust_length_s": "gust length (s)",
          "full_alt_m": "full-wind height (m)"}


@dataclass(frozen=True)
class Wind:
    """What the air does around a vehicle (m/s, degrees, seconds; see the module docstring).

    speed_m_s: steady wind at and above ``full_alt_m``; from_deg: where it blows from (0 north,
    90 east); turbulence_m_s: SIM_WIND_TURB-like scale; gust_m_s: peak of the discrete gusts
    (0 = none), gust_every_s: their mean interval, gust_length_s: each one's length (simulated
    seconds); full_alt_m: height above home of the full wind (0 = the same at every height).
    """

    speed_m_s: float = 0.0
    from_deg: float = 0.0
    turbulence_m_s: float = 0.0
    gust_m_s: float = 0.0
    gust_every_s: float = 60.0
    gust_length_s: float = 10.0
    full_alt_m: float = 60.0

    def __post_init__(self):
        for f in fields(self):
            v, label = getattr(self, f.name), LABELS[f.name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"wind {label} must be a finite number, got {v!r}")
            if f.name != "from_deg" and v < 0:
                raise ValueError(f"wind {label} must be >= 0, got {v:g}")
        for name in ("gust_every_s", "gust_length_s"):
            if getattr(self, name) <= 0:
                raise ValueError(f"wind {LABELS[name]} must be > 0, got {getattr(self, name):g}")
        object.__setattr__(self, "from_deg", float(self.from_deg) % 360.0)

    @classmethod
    def parse(cls, text: str) -> "Wind":
        """``SPEED,FROM_DEG[,TURB[,GUST]]`` (m/s, degrees it blows from, m/s, m/s), e.g.
        ``7,250,1.5``; ValueError with one line saying what is wrong."""
        parts = [p.strip() for p in str(text).split(",")]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"wind wants SPEED,FROM_DEG[,TURB[,GUST]] (numbers), got {text!r}") from None
        if not 2 <= len(vals) <= 4:
            raise ValueError(f"wind wants SPEED,FROM_DEG[,TURB[,GUST]], got {text!r}")
        names = ("speed_m_s", "from_deg", "turbulence_m_s", "gust_m_s")
        return cls(**dict(zip(names, vals)))

    @classmethod
    def of(cls, value) -> "Wind":
        """``value`` as a Wind: a Wind, a ``parse`` string, a mapping of fields, or None (calm)."""
        if value is None:
            return CALM
        if isinstance(value, Wind):
            return value
        if isinstance(value, str):
            return cls.parse(value)
        if isinstance(value, dict):
            return cls(**value)
        raise ValueError(f"a wind is a Wind, 'SPEED,FROM_DEG[,TURB[,GUST]]' or a mapping, got {value!r}")

    def updated(self, **changes) -> "Wind":
        """A copy with ``changes`` applied (checked again)."""
        return replace(self, **changes)

    @property
    def calm(self) -> bool:
        """No wind, no turbulence, no gusts."""
        return self.speed_m_s == 0 and self.turbulence_m_s == 0 and self.gust_m_s == 0

    def toward(self) -> tuple[float, float]:
        """Unit vector (east, north) of where the wind blows to."""
        a = math.radians(self.from_deg)
        return -math.sin(a), -math.cos(a)

    def steady_m_s(self, alt_m: float) -> tuple[float, float]:
        """The steady wind's velocity (east, north m/s, where the air moves) at ``alt_m`` metres
        above home."""
        v = self.speed_m_s
        if v == 0:
            return 0.0, 0.0
        if self.full_alt_m > 0 and alt_m < self.full_alt_m:
            v *= math.sqrt(max(alt_m, 0.0) / self.full_alt_m)
        te, tn = self.toward()
        return v * te, v * tn

    def describe(self) -> str:
        """One line: ``7 m/s from 250 deg, turbulence 1.5 m/s`` (or ``calm``)."""
        if self.calm:
            return "calm"
        out = f"{self.speed_m_s:g} m/s from {self.from_deg:g} deg"
        if self.turbulence_m_s:
            out += f", turbulence {self.turbulence_m_s:g} m/s"
        if self.gust_m_s:
            out += f", gusts {self.gust_m_s:g} m/s every ~{self.gust_every_s:g} s"
        return out


CALM = Wind()


class WindField:
    """One vehicle's air over simulated time: :meth:`step` it with the flight, then read
    :attr:`drift` (east, north m/s: the wind the vehicle moves with), :attr:`unfelt` (the gust
    its motion has not taken up yet, m/s east, north) and :attr:`estimate` (ArduPlane's WIND)."""

    def __init__(self, wind: Wind, seed: str, response_s: float = RESPONSE_S):
        self.rng = random.Random(seed)
        self.response_s = float(response_s)
        self.wind = CALM
        self.t_s = 0.0  # simulated seconds stepped
        self._turb = [0.0, 0.0]
        self._felt = [0.0, 0.0]
        self._gust: tuple[float, float, float] | None = None  # (start s, unit east, unit north)
        self._next_gust_s = math.inf
        self._factors: tuple | None = None  # (dt, turbulence decay, its noise, response, estimate)
        self.drift = (0.0, 0.0)
        self.unfelt = (0.0, 0.0)
        self.estimate = (0.0, 0.0)
        self.set(wind)

    def set(self, wind: Wind) -> None:
        """Change the air from now on (the turbulence and the vehicle's lag carry over)."""
        self.wind = Wind.of(wind)
        self._next_gust_s = (self.t_s + self.rng.expovariate(1.0 / self.wind.gust_every_s)
                             if self.wind.gust_m_s > 0 else math.inf)
        if self.wind.gust_m_s == 0:
            self._gust = None

    def _coefficients(self, dt: float) -> tuple:
        if self._factors is None or self._factors[0] != dt:
            a = math.exp(-dt / TURB_CORRELATION_S)
            self._factors = (dt, a, math.sqrt(1.0 - a * a), 1.0 - math.exp(-dt / self.response_s),
                             1.0 - math.exp(-dt / ESTIMATE_S))
        return self._factors

    def _gust_m_s(self) -> tuple[float, float]:
        """The discrete gust now (east, north m/s); starts the next one when due."""
        w = self.wind
        if self._gust is None and self.t_s >= self._next_gust_s:
            if w.speed_m_s > 0:
                ue, un = w.toward()
            else:
                a = self.rng.uniform(0.0, 2.0 * math.pi)
                ue, un = math.sin(a), math.cos(a)
            self._gust = (self.t_s, ue, un)
        if self._gust is None:
            return 0.0, 0.0
        start, ue, un = self._gust
        phase = (self.t_s - start) / w.gust_length_s
        if phase >= 1.0:
            self._gust = None
            self._next_gust_s = self.t_s + self.rng.expovariate(1.0 / w.gust_every_s)
            return 0.0, 0.0
        g = 0.5 * w.gust_m_s * (1.0 - math.cos(2.0 * math.pi * phase))
        return g * ue, g * un

    def step(self, dt: float, alt_m: float, airborne: bool) -> None:
        """Advance ``dt`` simulated seconds at ``alt_m`` metres above home (turbulence and gusts
        act in the air only, as SITL's)."""
        self.t_s += dt
        w = self.wind
        se, sn = w.steady_m_s(alt_m)
        _, a, noise, resp, est = self._coefficients(dt)
        if w.turbulence_m_s or w.gust_m_s or self._felt[0] or self._felt[1]:
            ge = gn = 0.0
            if airborne:
                if w.turbulence_m_s:
                    sigma = TURB_SIGMA_PER_M_S * w.turbulence_m_s * noise
                    self._turb[0] = a * self._turb[0] + sigma * self.rng.gauss(0.0, 1.0)
                    self._turb[1] = a * self._turb[1] + sigma * self.rng.gauss(0.0, 1.0)
                    ge, gn = self._turb
                if w.gust_m_s:
                    de, dn = self._gust_m_s()
                    ge, gn = ge + de, gn + dn
            fe, fn = self._felt
            fe, fn = fe + (ge - fe) * resp, fn + (gn - fn) * resp
            if abs(fe) < 1e-9 and abs(fn) < 1e-9 and not (ge or gn):
                fe = fn = 0.0  # settled: back to the calm fast path
            self._felt = [fe, fn]
            self.drift = (se + fe, sn + fn)
            self.unfelt = (ge - fe, gn - fn)
        else:
            self.drift = (se, sn)
            self.unfelt = (0.0, 0.0)
        if airborne:
            ee, en = self.estimate
            de, dn = self.drift
            self.estimate = (ee + (de - ee) * est, en + (dn - en) * est)
