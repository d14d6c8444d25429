import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MISSIONS = os.path.join(ROOT, "missions")


@pytest.fixture
def missions_dir():
    return MISSIONS


SMALL = """
name = "small"
[origin]
lat_deg = -35.363261
lon_deg = 149.165230
alt_m = 584.0
[airspace]
x_km = [0.0, 6.0]
y_km = [0.0, 6.0]
z_max_km = 1.0
[terrain]
kind = "peaks"
peaks = [ {{ x_km = 3.0, y_km = 3.0, height_km = 0.6, sx_km = 1.0, sy_km = 1.0 }} ]
[constraints]
clearance_km = 0.1
max_turn_deg = 60.0
max_segment_km = 1.0
safe_distance_km = 0.5
final_safe_distance_km = 0.2
[algorithm]
name = "mmaco-de"
ants = 6
iterations = 6
grid_km = 0.5
grid_z_km = 0.2
seed = 3
[[vehicle]]
sysid = 1
start_km = [0.0, 0.0, 0.0]
goal_km = [6.0, 6.0, 0.5]
cruise_speed_m_s = 20.0
min_speed_m_s = 14.0
max_speed_m_s = 28.0
{extra}
"""


def small_toml(extra=""):
    return SMALL.format(extra=extra)


@pytest.fixture(name="small_toml")
def small_toml_fixture():
    return small_toml
