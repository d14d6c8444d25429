"""gcs.flight.prediction: a state predicted ahead along the path, and the threats a re-plan from
such a state avoids (moving ones grown by their speed times the prediction's timing error)."""
import math

import numpy as np
import pytest

from gcs.flight.prediction import STATE_ERROR_FRACTION, advance_along, grown_for_prediction
from planner import Threat


def test_advance_along_follows_the_path_round_its_corner():
    path = np.array([[0.0, 0.0, 0.1], [1.0, 0.0, 0.1], [1.0, 1.0, 0.3]])
    q, course, nxt = advance_along([0.5, 0.0, 0.1], path, 1, 1.0)
    assert q == pytest.approx([1.0, 0.5, 0.2]) and nxt == 2 and course == pytest.approx(math.pi / 2)
    q, _, nxt = advance_along([0.5, 0.0, 0.1], path, 1, 9.0)  # stops at the last vertex
    assert q == pytest.approx(path[-1]) and nxt == 2


def test_only_moving_threats_grow_by_speed_times_the_prediction_error():
    storm = Threat("storm", 13.2, 13.9, 0.8, 2.0, 500.0, velocity_km_s=(0.0, 0.008), until_s=1100.0)
    sam = Threat("sam", 11.7, 11.7, 1.0, 2.0, 420.0)
    g_storm, g_sam = grown_for_prediction([storm, sam], 100.0)
    assert g_sam is sam
    assert g_storm.radius_km == pytest.approx(0.8 + 0.008 * STATE_ERROR_FRACTION * 100.0)  # +80 m
    assert (g_storm.x_km, g_storm.y_km, g_storm.velocity_km_s, g_storm.until_s) == (13.2, 13.9, (0.0, 0.008), 1100.0)
    assert grown_for_prediction([storm], 0.0)[0] is storm  # a paused fleet: the state is exact
