"""Mock vehicles started in-process (``sitl_mock``) for ``gcs replay --mock`` and ``gcs demo``:
booted at the plan's mission homes, flying with the scenario's limits in the scenario's wind
(``[environment]``), on one ephemeral UDP port."""
from __future__ import annotations

from sitl_mock import FlightParams, MockFleet, Wind

from .sitl import plan_homes

THREAT_SPEEDUP = 20.0  # a scenario with threats: a re-plan takes wall seconds in which a sped-up vehicle flies on


def mock_homes(plan, scenario) -> dict[int, tuple[float, float, float]]:
    """{sysid: (lat deg, lon deg, alt m AMSL)}: each planned vehicle's mission home, where a mock
    vehicle boots (as a SITL must, :func:`gcs.app.sitl.plan_homes`)."""
    return {s: h[:3] for s, h in plan_homes(plan, scenario).items()}


def scenario_wind(scenario) -> Wind:
    """The mock's air for the scenario's ``[environment]``: its steady wind (m/s, the direction
    it blows from) with the mock's seeded gusts peaking ``gust_m_s`` above it (about one a
    minute, 10 s long); no turbulence (the scenario gives none).  Calm without a wind."""
    env = scenario.environment
    return Wind(env.wind_speed_m_s, env.wind_from_deg, gust_m_s=env.gust_m_s)


def start_mock_fleet(scenario, sysids, *, speedup: float, **kw) -> MockFleet:
    """A started :class:`sitl_mock.MockFleet` (router topology, ephemeral port on 127.0.0.1) of
    the scenario's firmware personality, flying with the scenario's smallest bank limit and the
    vehicles' climb limit (``max_climb_m_s``, also used as the sink limit), telemetry capped at
    200 Hz wall (so a sped-up flight is well sampled), in the scenario's wind
    (:func:`scenario_wind`, unless ``wind=`` says otherwise).  Pass ``homes=mock_homes(plan,
    scenario)`` so the vehicles boot at their missions' homes."""
    vs = [scenario.vehicle(s) for s in sysids]
    flight = FlightParams(max_bank_deg=min(v.max_bank_deg for v in vs),
                          climb_rate_m_s=min(v.max_climb_m_s for v in vs),
                          sink_rate_m_s=min(v.max_climb_m_s for v in vs),
                          cruise_speed_m_s=min(v.cruise_speed_m_s for v in vs))
    kw.setdefault("max_wall_rate_hz", 200.0)
    kw.setdefault("wind", scenario_wind(scenario))
    return MockFleet(sysids=tuple(sysids), personality=scenario.mission.firmware, speedup=speedup,
                     flight=flight, **kw).start()
