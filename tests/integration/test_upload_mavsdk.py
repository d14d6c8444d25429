"""Our uploader against an independent implementation: three MAVSDK vehicles (MissionRawServer).

The items MAVSDK received must equal ours, field by field (integers exactly, floats as float32).
"""
from __future__ import annotations

import math

import pytest

pytest.importorskip("mavsdk")

from gcs.mission.items import Mission, MissionItem  # noqa: E402
from gcs.link.compare import compare_items  # noqa: E402
from gcs.link.uploader import (UploadResult, UploadSettings,  # noqa: E402
                               download_mission, set_current_item, upload_missions)

from tests.support.upload_helpers import LossyProxy, free_udp_port, mavsdk_vehicles, wait_for  # noqa: E402

pytestmark = pytest.mark.timeout(60)


def mission(sysid: int, n: int) -> Mission:
    items = [MissionItem(0, 6, 22, 1, 1, 0.0, 0.0, 0.0, math.nan, 473977000 + sysid,
                         85456000, 25.0)]
    items += [MissionItem(i, 6, 16, 0, 1, 1.5, 2.0, 0.0, math.nan,
                          473977000 + 1000 * i + sysid, 85456000 - 700 * i, 30.0 + 0.37 * i)
              for i in range(1, n - 1)]
    items.append(MissionItem(n - 1, 6, 21, 0, 1, 0.0, 0.0, 0.0, 0.0, 473977000, 85456000, 0.0))
    return Mission(sysid, tuple(items))


def assert_received(vehicles, missions, reports):
    for s, m in missions.items():
        r = reports[s]
        assert r.ok and r.result is UploadResult.ACCEPTED and r.verified, r
        v = vehicles[s]
        assert wait_for(lambda: v.received is not None, 2.0)
        assert compare_items(m.items, v.received) == []


def test_three_mavsdk_vehicles_one_connection_each_receive_exactly_our_items():
    with mavsdk_vehicles((1, 2, 3)) as vs:
        ms = {s: mission(s, 40) for s in vs}
        progress = []
        reps = upload_missions({s: v.url for s, v in vs.items()}, ms,
                               progress=lambda s, d, n: progress.append((s, d, n)))
        assert_received(vs, ms, reps)
        for s in vs:
            assert (s, 40, 40) in progress
        # a second upload replaces the first; the report carries the backup it took
        ms2 = {s: mission(s, 12) for s in vs}
        reps2 = upload_missions({s: v.url for s, v in vs.items()}, ms2)
        assert_received(vs, ms2, reps2)
        assert compare_items(reps2[2].previous, ms[2].items) == []
        d = download_mission(vs[3].url, 3)
        assert d.result.ok and compare_items(ms2[3].items, d.items) == []
        c = set_current_item(vs[1].url, 1, 2)
        assert c.result is UploadResult.ACCEPTED, c


def test_three_mavsdk_vehicles_behind_one_lossy_port_20_percent():
    with mavsdk_vehicles((1, 2, 3)) as vs:
        with LossyProxy([v.port for v in vs.values()], loss_up=0.2, loss_down=0.2,
                        seed=4) as px:
            ms = {s: mission(s, 8) for s in vs}
            reps = upload_missions(px.url, ms)
            assert px.counts["dropped"] > 0
            assert_received(vs, ms, reps)
            assert sum(r.retries for r in reps.values()) > 0


def test_absent_vehicle_is_no_vehicle_within_the_discovery_bound():
    with mavsdk_vehicles((1,)) as vs:
        dead = free_udp_port()
        ms = {1: mission(1, 5), 2: mission(2, 5)}
        reps = upload_missions({1: vs[1].url, 2: f"udpout:127.0.0.1:{dead}"}, ms,
                               settings=UploadSettings(discover_timeout_s=2.0))
        assert reps[2].result is UploadResult.NO_VEHICLE and not reps[2].ok
        assert reps[1].ok
