"""Wind: a vehicle's speed over the ground is its speed through the air plus the wind.

The wind of ``[environment]`` is a horizontal vector w (m/s, east and north): it blows *from*
``wind_from_deg`` (compass, 0 north, 90 east) at ``wind_speed_m_s``, so w = -speed (sin a, cos a).
A vehicle holding a straight track of unit direction e (3-D: a climbing leg too) at airspeed A
crabs into the crosswind: its ground velocity is G e with |G e - w| = A, so

    G = e.w + sqrt(A^2 - |w|^2 + (e.w)^2)          (the ground speed along the track, m/s)

real only while the crosswind |w - (e.w) e| is below A, and a headway only while G > 0.  Conversely
the airspeed a ground speed G needs is |G e - w|.  A plane's speed limits are airspeeds (what
ArduPlane commands); a copter commands its ground speed (ArduCopter's WPNAV_SPEED) and cannot fly
faster than its top speed through the air either.  A plane's turn over the ground is widest
downwind: radius (A + |w|)^2 / (g tan bank) at its top airspeed in the gusts.  Vertical legs (a
take-off or a landing on the spot) are timed in still air: the vehicle climbs or sinks where it is.
numpy only, vectorised over legs; speeds m/s, directions any length (normalised here).
"""
from __future__ import annotations

import math

import numpy as np

G_M_S2 = 9.80665
MIN_GROUND_M_S = 1.0  # a leg whose best ground speed is below this makes no headway: refused


def wind_vector_m_s(speed_m_s: float, from_deg: float) -> np.ndarray:
    """The wind blowing from ``from_deg`` (compass) at ``speed_m_s``, as (east, north, up) m/s."""
    a = math.radians(from_deg)
    return np.array([-speed_m_s * math.sin(a), -speed_m_s * math.cos(a), 0.0])


def scenario_wind(scenario, gusts: bool = False) -> np.ndarray:
    """The steady wind of ``scenario`` (``gusts``: at its gust speed) as (east, north, up) m/s."""
    env = scenario.environment
    return wind_vector_m_s(env.wind_speed_m_s + (env.gust_m_s if gusts else 0.0), env.wind_from_deg)


def _unit(direction) -> np.ndarray:
    d = np.atleast_2d(np.asarray(direction, float))
    if d.shape[-1] == 2:
        d = np.concatenate([d, np.zeros(d.shape[:-1] + (1,))], axis=-1)
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    return d / np.where(n > 0, n, 1.0)


def ground_speed_m_s(airspeed_m_s, direction, wind_m_s) -> np.ndarray:
    """Ground speed (m/s) along each track ``direction`` ((n, 2) or (n, 3), or one vector) flown at
    ``airspeed_m_s`` (scalar or per track) in the wind ``wind_m_s`` (2 or 3 components); NaN where
    the crosswind is stronger than the airspeed.  A vertical track is timed in still air."""
    e = _unit(direction)
    w = np.zeros(3)
    w[:len(wind_m_s)] = np.asarray(wind_m_s, float)[:3]
    a = np.asarray(airspeed_m_s, float)
    ew = e @ w
    disc = a**2 - w @ w + ew**2
    with np.errstate(invalid="ignore"):
        g = ew + np.sqrt(np.where(disc >= 0, disc, np.nan))
    vertical = np.hypot(e[:, 0], e[:, 1]) < 1e-9
    return np.where(vertical, a, g)


def airspeed_m_s(ground_m_s, direction, wind_m_s) -> np.ndarray:
    """The airspeed (m/s) that flies each track ``direction`` at ground speed ``ground_m_s`` in the
    wind: |G e - w| (a vertical track: G itself)."""
    e = _unit(direction)
    w = np.zeros(3)
    w[:len(wind_m_s)] = np.asarray(wind_m_s, float)[:3]
    g = np.asarray(ground_m_s, float)
    vertical = np.hypot(e[:, 0], e[:, 1]) < 1e-9
    return np.where(vertical, g, np.linalg.norm(g[..., None] * e - w, axis=-1))


def ground_turn_radius_km(airspeed_m_s: float, bank_deg: float, wind_speed_m_s: float = 0.0) -> float:
    """The widest radius (km) over the ground of a coordinated turn at ``airspeed_m_s`` and bank
    ``bank_deg`` in a wind of ``wind_speed_m_s``: flown downwind, (A + |w|)^2 / (g tan bank)."""
    return (airspeed_m_s + wind_speed_m_s) ** 2 / (G_M_S2 * math.tan(math.radians(bank_deg))) / 1000.0


def compass_deg(direction) -> float:
    """The compass bearing (deg, 0 north, 90 east) of a horizontal direction (east, north, ...)."""
    return math.degrees(math.atan2(float(direction[0]), float(direction[1]))) % 360.0
