"""The windowed transfers on lossy links (issue 11), on fake time: against a vehicle that
follows MAVSDK's MissionRawServer rules (read from its mission transfer server and measured on
v4.1.0), the PING-measured RTT and the samples that may come on a vehicle's own timer.

Messages are packed and parsed by pymavlink; times are seconds of an injected clock.
"""
from __future__ import annotations

import pytest

from gcs.link.compare import compare_items
from gcs.dialect import MAV
from gcs.link.download_op import DownloadOp
from gcs.link.job import VehicleJob
from gcs.link.uploader import run_jobs
from gcs.link.rtt import RttEstimator
from gcs.link.settings import UploadSettings
from gcs.mission.items import MissionItem

from tests.gcs.test_upload_state import missions
from tests.support.link_messages import item_msg, items, wire
from tests.support.fake_link import FakeClock, FakeNet, session

S = UploadSettings()
TIMER_S, RETRIES = 0.5, 5  # MAVSDK: DEFAULT_TIMEOUT_S and the transfer server's retries


class MavsdkLikeVehicle:
    """The vehicle side of MAVSDK's MissionRawServer, as far as timing goes.

    Upload (we send): request the next item; every item received, duplicates and items ahead
    included, restarts the 0.5 s timer; the timer re-requests; 5 requests without progress end
    the transfer; the final ACK is sent once.  Download: COUNT re-sent on the timer until a
    request; a request above the next item is ignored, one below it goes back (at most 5
    copies since the last request for the next item), the timer without a request counts as a
    copy too; REQUEST_LIST is ignored while a download is in progress.  HEARTBEAT at 1 Hz.
    """

    def __init__(self, sysid, net):
        self.sysid, self.net = sysid, net
        self.mav = MAV.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser = MAV.MAVLink(None)
        self.stored: list[MissionItem] = []
        self.rx = None  # [count, next, items, retries, timer deadline]
        self.tx = None  # [next, retries, deadline, counting]
        self.next_hb = 0.0
        self.aborted = 0  # transfers this vehicle gave up on its side

    def out(self, msg):
        self.net.to_gcs(msg.pack(self.mav))

    def receive(self, buf, now):
        for m in self.parser.parse_buffer(buf) or []:
            if getattr(m, "target_system", self.sysid) in (0, self.sysid):
                self.handle(m, now)

    def handle(self, m, now):
        k = m.get_type()
        if k == "PING" and m.target_system == 0:
            self.out(MAV.MAVLink_ping_message(m.time_usec, m.seq, 255, 190))
        elif k == "MISSION_COUNT" and self.rx is None and self.tx is None:
            if m.count == 0:
                self.stored = []
                self.out(MAV.MAVLink_mission_ack_message(255, 190, 0, 0))
                return
            self.rx = [m.count, 0, [], 0, 0.0]
            self._request(now)
        elif k == "MISSION_ITEM_INT" and self.rx is not None:
            self.rx[4] = now + TIMER_S  # refreshed before the seq is checked
            count, nxt, got = self.rx[:3]
            if m.seq != nxt:
                return
            got.append(MissionItem.from_message(m))
            if nxt + 1 == count:
                self.stored, self.rx = got, None
                self.out(MAV.MAVLink_mission_ack_message(255, 190, 0, 0))
                return
            self.rx[1], self.rx[3] = nxt + 1, 0
            self._request(now)
        elif k == "MISSION_REQUEST_LIST" and self.tx is None:
            self.tx = [0, 1, now + TIMER_S, True]
            self.out(MAV.MAVLink_mission_count_message(255, 190, len(self.stored), 0))
        elif k == "MISSION_REQUEST_INT" and self.tx is not None:
            self._serve(int(m.seq), now)
        elif k == "MISSION_ACK" and self.tx is not None:
            self.tx = None

    def _request(self, now):
        self.rx[3] += 1
        self.rx[4] = now + TIMER_S
        self.out(MAV.MAVLink_mission_request_int_message(255, 190, self.rx[1], 0))

    def _serve(self, seq, now):
        nxt, retries = self.tx[0], self.tx[1]
        self.tx[3] = False
        if seq > nxt or seq >= len(self.stored):
            return  # "sequence incorrect": ignored, the timer not refreshed
        if seq < nxt and retries >= RETRIES:
            self.tx, self.aborted = None, self.aborted + 1
            return
        retries = 0 if seq == nxt else retries
        self.out(self.stored[seq].to_message(self.mav, 255, 190))
        self.tx = [seq + 1, retries + 1, now + TIMER_S, False]

    def tick(self, now):
        if now >= self.next_hb:
            self.out(MAV.MAVLink_heartbeat_message(2, 0, 0, 0, 4, 3))
            self.next_hb = now + 1.0
        if self.rx is not None and now >= self.rx[4]:
            if self.rx[3] >= RETRIES:
                self.rx, self.aborted = None, self.aborted + 1
            else:
                self._request(now)
        if self.tx is not None and now >= self.tx[2]:
            self.tx[1] += 1
            self.tx[2] = now + TIMER_S
            if self.tx[1] > RETRIES:
                self.tx, self.aborted = None, self.aborted + 1
            elif self.tx[3]:
                self.out(MAV.MAVLink_mission_count_message(255, 190, len(self.stored), 0))


def mavsdk_fleet(loss, seed, n_items):
    clock = FakeClock()
    net = FakeNet(clock, loss=loss, seed=seed, latency_s=0.0005)
    vs = {s: MavsdkLikeVehicle(s, net) for s in (1, 2, 3)}
    for v in vs.values():
        net.add(v)
    ms = missions(n_items)
    jobs = {s: VehicleJob(s, S, mission=m) for s, m in ms.items()}
    run_jobs(session(net), jobs, S, max_seconds=300)
    return clock, vs, ms, {s: j.report for s, j in jobs.items()}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mavsdk_like_vehicles_at_30_percent_loss_verified_on_fake_time(seed):
    """Every vehicle verified and holding exactly our items, and (virtual time, not wall
    time) no waiting on the vehicle's timer item by item: under one 0.5 s timer per five
    items (the lock-step uploader before the window took 24 s of virtual time for seed 1)."""
    clock, vs, ms, reps = mavsdk_fleet(0.3, seed, 100)
    for s, r in reps.items():
        assert r.ok and r.verified, (seed, r)
        assert compare_items(ms[s].items, vs[s].stored) == []
    assert clock.t < 100 / 5 * TIMER_S, clock.t


def test_mavsdk_like_vehicles_loss_free_no_resend():
    clock, vs, ms, reps = mavsdk_fleet(0.0, 0, 50)
    assert all(r.ok for r in reps.values())
    assert sum(r.retries for r in reps.values()) == 0
    assert sum(v.aborted for v in vs.values()) == 0


# ------------------------------------------------------------------------- the RTT ----

def test_a_sample_as_late_as_the_vehicle_timer_is_an_upper_bound_on_a_fast_link():
    r = RttEstimator(S)
    for _ in range(10):
        r.sample(0.001)
    r.sample(0.5)  # the vehicle answered on its own 0.5 s timer, not one RTT
    assert r.srtt < 0.01
    slow = RttEstimator(S)
    for _ in range(10):
        slow.sample(0.4)
    slow.sample(0.5)  # a link known to be that slow: a real sample
    assert slow.srtt > 0.4


def test_a_ping_answer_is_a_clean_sample_and_pings_stop_once_measured():
    r = RttEstimator(S)
    p = r.ping(1.0)
    assert p is not None and p.get_type() == "PING" and p.target_system == 0
    assert r.ping(1.0 + S.ping_period_s / 2) is None  # one per period
    own = wire(MAV.MAVLink_ping_message(p.time_usec, p.seq, 0, 0))
    r.on_ping(own, 1.6)  # the vehicle's own request (target 0), not an answer
    assert r.srtt is None
    r.on_ping(wire(MAV.MAVLink_ping_message(p.time_usec, p.seq, 255, 190)), 1.6)
    assert r.srtt == pytest.approx(0.6) and not r.provisional  # 0.6 s: echoed, never a bound
    assert r.ping(5.0) is None  # measured: no more pings


# ---------------------------------------------------------------- the windowed download ----

def _windowed_download(n, window=4):
    op = DownloadOp(1, UploadSettings(window=window), lookahead=True)
    op.rtt.loss = 1.0  # a lossy link
    op.start(0.0)
    count = wire(MAV.MAVLink_mission_count_message(255, 190, n, 0))
    return op, [m.seq for m in op.on_message(count, 0.001)]


def test_windowed_download_asks_in_order_from_the_first_missing_item():
    its = items(8)
    op, first = _windowed_download(8)
    assert first == [0, 1, 2, 3]
    assert [m.seq for m in op.on_message(item_msg(its[0]), 0.002)] == [4]  # the window slides
    # item 1 lost: item 2 shows it, the window starts over from 1, once
    assert [m.seq for m in op.on_message(item_msg(its[2]), 0.003)] == [1, 2, 3, 4]
    assert op.on_message(item_msg(its[3]), 0.003) == []
    assert [m.seq for m in op.on_message(item_msg(its[1]), 0.004)] == [5]
    t, again = 0.004, []
    while not again:  # the items after 1 were dropped: asked again from 2 on a timeout
        t += 0.001
        again = [m.seq for m in op.poll(t)]
    assert again == [2, 3, 4, 5]


def test_windowed_download_asks_from_the_one_before_when_only_the_last_is_missing():
    """A request for the item after one MAVSDK sent renews its limit of 5 copies: alone, the
    requests for the last item would end its side after 5 lost copies."""
    its = items(3)
    op, _ = _windowed_download(3)
    op.on_message(item_msg(its[0]), 0.002)
    op.on_message(item_msg(its[1]), 0.002)
    t, again = 0.002, []
    while not again:
        t += 0.001
        again = [m.seq for m in op.poll(t)]
    assert again == [1, 2]
    fin = op.on_message(item_msg(its[2]), t)
    assert [m.get_type() for m in fin] == ["MISSION_ACK"] * 2 and op.result.ok


def test_windowed_download_restarts_only_after_a_silence():
    op, _ = _windowed_download(5)
    t, restart = 0.001, None
    while restart is None:
        t += 0.001
        if any(m.get_type() == "MISSION_REQUEST_LIST" for m in op.poll(t)):
            restart = t
        assert not op.done
    assert restart >= S.download_restart_s
