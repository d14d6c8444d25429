"""sitl_mock.geodesy (plain floats, the telemetry's hot path) against pymap3d."""
import random

import pymap3d
import pytest

from sitl_mock.geodesy import LocalFrame, ecef_to_geodetic, geodetic_to_ecef


@pytest.mark.parametrize("home", [(47.397742, 8.545594, 488.0), (-35.363261, 149.16523, 584.0),
                                  (0.0, 0.0, 0.0), (78.2, -15.6, 10.0), (-89.9, 120.0, 2800.0)])
def test_local_to_geodetic_agrees_with_pymap3d(home):
    rng = random.Random(7)
    frame = LocalFrame(home)
    for _ in range(300):
        e, n, u = rng.uniform(-20e3, 20e3), rng.uniform(-20e3, 20e3), rng.uniform(-100, 3000)
        lat, lon, h = frame.to_geodetic(e, n, u)
        rlat, rlon, rh = pymap3d.enu2geodetic(e, n, u, *home)
        assert lat == pytest.approx(float(rlat), abs=1e-11)  # < 1 um
        assert lon == pytest.approx(float(rlon), abs=1e-9 if abs(home[0]) > 89 else 1e-11)
        assert h == pytest.approx(float(rh), abs=1e-6)


def test_round_trip_and_poles():
    for p in [(47.3, 8.5, 500.0), (-12.0, -77.0, -20.0), (89.9999, 10.0, 100.0)]:
        lat, lon, h = ecef_to_geodetic(*geodetic_to_ecef(*p))
        assert (lat, lon, h) == pytest.approx(p, abs=1e-9)
    lat, _, h = ecef_to_geodetic(0.0, 0.0, 6356852.31424518)
    assert lat == 90.0 and h == pytest.approx(100.0, abs=1e-6)
