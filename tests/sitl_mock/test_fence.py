"""The mock's fence geometry and messages (sitl_mock/fence.py), as ArduPilot's AC_PolyFence_loader
and AC_Fence have them; the flight that uses them is held to SITL in
tests/sitl/test_sitl_fence_flight.py."""
from __future__ import annotations

from sitl_mock._mav import mavlink2 as m
from sitl_mock.fence import TYPE_ALT_MAX, TYPE_CIRCLE, TYPE_ZONES, Zones, fence_names
from sitl_mock.items import FENCE, Item


def _it(cmd, e, n, p1):
    # local metres as "degE7" through an identity frame (to_local below)
    return Item(0, m.MAV_FRAME_GLOBAL_INT, cmd, 0, 1, p1, 0, 0, 0, round(e * 1e7), round(n * 1e7), 0.0, FENCE)


def _zones(items):
    return Zones(items, lambda lat, lon: (lat, lon, 0.0))


def test_fence_names_as_ardupilot_writes_them():
    assert fence_names(TYPE_ZONES) == "Polygon fence"
    assert fence_names(TYPE_ALT_MAX | TYPE_CIRCLE) == "Max Alt and Circle fences"
    assert fence_names(TYPE_ALT_MAX | TYPE_CIRCLE | TYPE_ZONES) == "Max Alt, Circle and Polygon fences"


def test_inside_an_exclusion_outside_an_inclusion_is_a_breach():
    ex = _zones([_it(m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 100.0, 0.0, 50.0)])
    assert ex.depth(0.0, 0.0) is None and ex.depth(100.0, 10.0) == 40.0
    inc = _zones([_it(m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0.0, 0.0, 200.0)])
    assert inc.depth(0.0, 150.0) is None and inc.depth(0.0, 250.0) == 50.0
    square = [(0, 0), (0, 10), (10, 10), (10, 0)]
    poly = _zones([_it(m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, e, n, 4) for e, n in square]
                  + [_it(m.MAV_CMD_NAV_FENCE_RETURN_POINT, -20.0, -20.0, 0)])
    assert poly.depth(5.0, 5.0) == 0.0 and poly.depth(15.0, 5.0) is None and poly.ret == (-20.0, -20.0)
