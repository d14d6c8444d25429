"""GeoJSON export: valid RFC 7946 structure; coordinates round-trip to local km within 1 mm."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import Origin, PlanResult, VehiclePlan, load_scenario

from gcs.mission.geojson import geodetic_to_local, local_to_geodetic, plan_to_geojson, write_geojson

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(ROOT / "missions" / "paper_scenario2.toml")


@pytest.fixture(scope="module")
def plan(scenario):
    vps = []
    for i, v in enumerate(scenario.vehicles):
        f = np.linspace(0.0, 1.0, 9)[:, None]
        p = np.array(v.start_km) + f * (np.subtract(v.goal_km, v.start_km))
        p[1:-1, 2] += 0.4 + 0.1 * i
        L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        vps.append(VehiclePlan(v.sysid, p, L, float(np.linalg.norm(np.subtract(v.goal_km, v.start_km))), 20.0,
                               L * 50.0))
    return PlanResult(scenario.name, "mmaco-de", True, "hand-built", tuple(vps), 2, 0.5, 0.1, 0.0, {}, 25, 0.1)


def is_position(p):
    return (isinstance(p, list) and len(p) == 3 and all(isinstance(x, float) for x in p)
            and -180 <= p[0] <= 180 and -90 <= p[1] <= 90)


def test_structure_is_geojson(plan, scenario):
    doc = plan_to_geojson(plan, scenario)
    assert doc["type"] == "FeatureCollection"
    assert isinstance(doc["features"], list)
    json.dumps(doc, allow_nan=False)  # serialisable, no NaN/inf
    kinds = {}
    for f in doc["features"]:
        assert f["type"] == "Feature" and isinstance(f["properties"], dict)
        g = f["geometry"]
        kinds.setdefault(f["properties"]["role"], []).append(f["properties"]["sysid"])
        if g["type"] == "LineString":
            assert len(g["coordinates"]) >= 2 and all(is_position(p) for p in g["coordinates"])
        else:
            assert g["type"] == "Point" and is_position(g["coordinates"])
    ids = [v.sysid for v in plan.vehicles]
    assert kinds == {"path": ids, "start": ids, "goal": ids}


def test_path_properties(plan, scenario):
    doc = plan_to_geojson(plan, scenario)
    paths = [f for f in doc["features"] if f["properties"]["role"] == "path"]
    for f, v in zip(paths, plan.vehicles):
        pr = f["properties"]
        assert pr["sysid"] == v.sysid
        assert pr["length_km"] == v.length_km and pr["speed_m_s"] == v.speed_m_s and pr["arrival_s"] == v.arrival_s
        assert pr["waypoints"] == len(v.path_km) == len(f["geometry"]["coordinates"])
        assert pr["best_colony"] == (v.sysid == 2)


@pytest.mark.parametrize("vertical", ["datum", "enu"])
def test_coordinates_round_trip_to_local_km_within_1mm(plan, scenario, vertical):
    doc = plan_to_geojson(plan, scenario, vertical=vertical)
    o = scenario.origin

    def to_local_km(coords, o):
        if vertical == "enu":  # plain geodetic2enu inverts the ENU reading
            c = np.asarray(coords, dtype=float)
            e, n, u = pymap3d.geodetic2enu(c[:, 1], c[:, 0], c[:, 2], o.lat_deg, o.lon_deg, o.alt_m)
            return np.stack([e, n, u], axis=-1) / 1000.0
        return geodetic_to_local(coords, o, "datum")

    paths = [f for f in doc["features"] if f["properties"]["role"] == "path"]
    for f, v in zip(paths, plan.vehicles):
        back = to_local_km(f["geometry"]["coordinates"], o)
        assert np.max(np.abs(back - v.path_km)) < 1e-6  # km: 1 mm
    for f in doc["features"]:
        if f["geometry"]["type"] == "Point":
            v = plan.vehicle(f["properties"]["sysid"])
            want = v.path_km[0] if f["properties"]["role"] == "start" else v.path_km[-1]
            assert np.max(np.abs(to_local_km([f["geometry"]["coordinates"]], o)[0] - want)) < 1e-6


@pytest.mark.parametrize("vertical", ["datum", "enu"])
def test_origin_maps_to_origin_and_axes_point_the_right_way(scenario, vertical):
    o = scenario.origin
    g = local_to_geodetic([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], o, vertical)
    assert g[0] == pytest.approx([o.lon_deg, o.lat_deg, o.alt_m], abs=1e-9)
    assert g[1, 0] > o.lon_deg and g[1, 1] == pytest.approx(o.lat_deg, abs=1e-6)  # x is east
    assert g[2, 1] > o.lat_deg and g[2, 0] == pytest.approx(o.lon_deg, abs=1e-9)  # y is north
    assert g[3, 2] == pytest.approx(o.alt_m + 1000.0, abs=1e-6)  # z is up, in m
    # 1 km north is about 1/111 degree of latitude
    assert (g[2, 1] - o.lat_deg) == pytest.approx(1 / 110.95, rel=0.01)


def test_datum_reading_keeps_altitude_above_origin_level(plan, scenario):
    o = scenario.origin
    enu = plan_to_geojson(plan, scenario, vertical="enu")
    lev = plan_to_geojson(plan, scenario)
    assert lev["vertical"] == "datum" and enu["vertical"] == "enu"
    for fe, fl, v in zip(enu["features"][::3], lev["features"][::3], plan.vehicles):
        ce, cl = np.array(fe["geometry"]["coordinates"]), np.array(fl["geometry"]["coordinates"])
        np.testing.assert_allclose(cl[:, 2], o.alt_m + 1000.0 * v.path_km[:, 2], atol=1e-3)
        # the tangent plane rises over the curved Earth: about r^2 / 2R m at r km from the origin
        r = np.hypot(v.path_km[:, 0], v.path_km[:, 1]) * 1000.0
        np.testing.assert_allclose(ce[:, 2] - cl[:, 2], r**2 / (2 * 6.371e6), rtol=0.02, atol=0.01)
    with pytest.raises(ValueError, match="vertical"):
        plan_to_geojson(plan, scenario, vertical="agl")


@settings(max_examples=60, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-0.5, 10), st.floats(-60, 60), st.floats(-179, 179))
def test_round_trip_anywhere(x, y, z, lat, lon):
    o = Origin(lat, lon, 100.0)
    for vertical in ("datum", "enu"):
        g = local_to_geodetic([[x, y, z]], o, vertical)
        rounded = [[round(float(a), 10) for a in g[0, :2]] + [round(float(g[0, 2]), 4)]]
        assert np.max(np.abs(geodetic_to_local(rounded, o, vertical)[0] - [x, y, z])) < 1e-6
    e, n, u = pymap3d.geodetic2enu(g[0, 1], g[0, 0], g[0, 2], lat, lon, 100.0)  # "enu" is plain ENU
    assert np.max(np.abs(np.array([e, n, u]) / 1000.0 - [x, y, z])) < 1e-6


def test_default_agrees_with_the_missions_the_vehicles_fly(plan, scenario):
    from gcs.mission.geodesy import local_to_latlon_e7

    doc = plan_to_geojson(plan, scenario)
    paths = [f for f in doc["features"] if f["properties"]["role"] == "path"]
    for f, v in zip(paths, plan.vehicles):
        c = np.array(f["geometry"]["coordinates"])
        lat_e7, lon_e7 = local_to_latlon_e7(v.path_km[:, 0], v.path_km[:, 1], scenario.origin)
        np.testing.assert_allclose(c[:, 1] * 1e7, lat_e7, atol=0.51)  # same point to the degE7 step
        np.testing.assert_allclose(c[:, 0] * 1e7, lon_e7, atol=0.51)
        np.testing.assert_allclose(c[:, 2], scenario.origin.alt_m + 1000.0 * v.path_km[:, 2], atol=1e-3)


def test_write_geojson(plan, scenario, tmp_path):
    out = write_geojson(plan, scenario, tmp_path / "sub" / "plan.geojson")
    assert out.endswith("plan.geojson")
    with open(out) as f:
        assert json.load(f) == plan_to_geojson(plan, scenario)
    assert not (tmp_path / "sub" / "plan.geojson.tmp").exists()
