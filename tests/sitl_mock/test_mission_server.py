"""MissionServer (vehicle side of the mission protocol) against a fake clock and a list link."""
import pytest

from sitl_mock import ARDUPILOT, PX4, Item, MissionServer, mission_crc32, opaque_id_of
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.testing import waypoints

GCS = (255, 190)
HOME = (473977420, 85455940, 488.0)


class Harness:
    def __init__(self, personality, capacity=100):
        self.out = []
        self.texts = []
        self.current = []
        self.ms = MissionServer(personality, capacity, self.out.append, lambda: HOME,
                                lambda sev, t: self.texts.append(t),
                                on_current=self.current.append)
        self.t = 0.0

    def feed(self, msg, src=GCS):
        self.ms.handle(msg, src, self.t)

    def advance(self, dt):
        self.t += dt
        self.ms.tick(self.t)

    def take(self):
        out, self.out[:] = list(self.out), []
        return out


def count(n, mt=0):
    return m.MAVLink_mission_count_message(1, 1, n, mt)


def item_msg(it, seq=None, mt=None):
    return m.MAVLink_mission_item_int_message(
        1, 1, it.seq if seq is None else seq, it.frame, it.command, it.current, it.autocontinue,
        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
        it.mission_type if mt is None else mt)


def upload_all(h, items, mt=0, src=GCS):
    h.feed(count(len(items), mt), src)
    for it in items:
        h.feed(item_msg(it), src)


def acks(msgs):
    return [x for x in msgs if x.get_type() == "MISSION_ACK"]


def test_px4_upload_requests_each_seq_with_request_int_and_acks_with_crc():
    h = Harness(PX4)
    items = waypoints(5)
    h.feed(count(5))
    seen = []
    for _ in range(5):
        req = h.take()
        assert len(req) == 1 and req[0].get_type() == "MISSION_REQUEST_INT"
        assert (req[0].target_system, req[0].target_component) == GCS
        seen.append(req[0].seq)
        h.feed(item_msg(items[req[0].seq]))
    assert seen == [0, 1, 2, 3, 4]
    (ack,) = h.take()
    assert ack.get_type() == "MISSION_ACK" and ack.type == m.MAV_MISSION_ACCEPTED
    assert h.ms.store[0] == items
    assert ack.opaque_id == mission_crc32(items) != 0
    # the opaque_id survives real framing and a receiver whose dialect lacks the field
    buf = ack.pack(MAVLink(None, srcSystem=1, srcComponent=1))
    parsed = MAVLink(None).parse_buffer(buf)[0]
    assert not hasattr(parsed, "opaque_id") and opaque_id_of(parsed) == ack.opaque_id


def test_ardupilot_asks_with_mission_request_id_40():
    h = Harness(ARDUPILOT)
    h.feed(count(2))
    (req,) = h.take()
    assert req.get_msgId() == 40 and req.seq == 0


@pytest.mark.parametrize("pers,nak", [(ARDUPILOT, True), (PX4, False)])
def test_out_of_sequence_item_dropped_and_re_requested(pers, nak):
    h = Harness(pers)
    items = waypoints(3)
    h.feed(count(3))
    h.take()
    h.feed(item_msg(items[2]))  # skip ahead
    out = h.take()
    kinds = [x.get_type() for x in out]
    assert kinds[-1] in ("MISSION_REQUEST", "MISSION_REQUEST_INT") and out[-1].seq == 0
    assert bool(acks(out) and acks(out)[0].type == m.MAV_MISSION_INVALID_SEQUENCE) == nak
    assert h.ms.uploading  # not terminal
    for it in items:
        h.feed(item_msg(it))
    assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED
    assert h.ms.stats.out_of_sequence == 1


@pytest.mark.parametrize("pers", [ARDUPILOT, PX4])
def test_re_request_on_silence_then_cancel_after_stall(pers):
    h = Harness(pers)
    h.feed(count(3))
    h.take()
    h.advance(pers.re_request_s * 0.9)
    assert h.take() == []
    h.advance(pers.re_request_s * 0.2)
    (req,) = h.take()
    assert req.seq == 0
    while h.t + 0.05 < pers.stall_s - 1e-6:
        h.advance(0.05)
    assert h.ms.uploading
    h.advance(pers.stall_s - h.t)
    out = h.take()
    assert acks(out)[-1].type == m.MAV_MISSION_OPERATION_CANCELLED
    assert not h.ms.uploading
    assert pers.re_request_s == (1.0 if pers is ARDUPILOT else 0.25)
    assert pers.stall_s == (8.0 if pers is ARDUPILOT else 5.0)


def test_no_space_above_capacity():
    h = Harness(PX4, capacity=4)
    h.feed(count(5))
    (ack,) = h.take()
    assert ack.type == m.MAV_MISSION_NO_SPACE
    h.feed(count(4))
    assert h.take()[0].get_type() == "MISSION_REQUEST_INT"


def test_ardupilot_boot_window_no_space_with_statustext_then_silence_then_accepts():
    h = Harness(ARDUPILOT)
    h.ms.reboot(0.0)
    h.ms.open_boot_window(0.0, 2.0, 0.5)  # the vehicle opens it at its first client message
    h.feed(count(3))
    (ack,) = h.take()
    assert ack.type == m.MAV_MISSION_NO_SPACE
    assert h.texts == ["Only 0 items are supported"]
    h.advance(2.0)
    h.feed(count(3))
    assert h.take() == []  # briefly no answer at all, as the real one after its window
    h.advance(0.5)
    upload_all(h, waypoints(3))
    assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED


def test_second_uploader_denied_first_continues():
    h = Harness(PX4)
    items = waypoints(2)
    h.feed(count(2))
    h.take()
    h.feed(count(2), src=(254, 190))
    (deny,) = h.take()
    assert deny.type == m.MAV_MISSION_DENIED and deny.target_system == 254
    h.feed(item_msg(items[0]), src=(254, 190))  # ignored: not the uploader
    assert h.take() == []
    h.feed(item_msg(items[0]))
    h.feed(item_msg(items[1]))
    assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize("pers,frame,command,result", [
    (PX4, m.MAV_FRAME_LOCAL_NED, 16, m.MAV_MISSION_UNSUPPORTED_FRAME),
    (ARDUPILOT, m.MAV_FRAME_BODY_FRD, 16, m.MAV_MISSION_UNSUPPORTED_FRAME),
    (PX4, m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 16, m.MAV_MISSION_UNSUPPORTED_FRAME),
    (PX4, 6, m.MAV_CMD_DO_SET_SERVO, m.MAV_MISSION_UNSUPPORTED),
    (ARDUPILOT, 6, m.MAV_CMD_NAV_RALLY_POINT, m.MAV_MISSION_UNSUPPORTED),
])
def test_unsupported_frame_or_command_ends_transfer(pers, frame, command, result):
    h = Harness(pers)
    bad = Item(0, frame, command, 0, 1, 0, 0, 0, 0, 1, 2, 3.0)
    h.feed(count(1))
    h.take()
    h.feed(item_msg(bad))
    (ack,) = acks(h.take())
    assert ack.type == result
    assert not h.ms.uploading


def test_ardupilot_accepts_terrain_frame():
    h = Harness(ARDUPILOT)
    items = waypoints(2, frame=m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
    upload_all(h, items)
    assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED


def _failed_replace(pers):
    h = Harness(pers)
    old = waypoints(4, alt_m=100)
    upload_all(h, old)
    h.take()
    new = waypoints(3, alt_m=10)
    h.feed(count(3))
    h.feed(item_msg(new[0]))
    h.feed(item_msg(Item(1, m.MAV_FRAME_LOCAL_NED, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0.0)))
    assert acks(h.take())[-1].type == m.MAV_MISSION_UNSUPPORTED_FRAME
    return h, old, new


def test_px4_atomic_keeps_old_mission_after_failed_upload():
    h, old, _ = _failed_replace(PX4)
    assert h.ms.store[0] == old


def test_ardupilot_non_atomic_leaves_mixed_mission_after_failed_upload():
    h, old, new = _failed_replace(ARDUPILOT)
    assert h.ms.store[0] == [new[0], old[1], old[2]]


def test_download_ardupilot_reports_home_as_seq0_and_non_int_frames():
    h = Harness(ARDUPILOT)
    items = waypoints(3)
    upload_all(h, items)
    h.take()
    h.feed(m.MAVLink_mission_request_list_message(1, 1, 0))
    (cnt,) = h.take()
    assert cnt.get_type() == "MISSION_COUNT" and cnt.count == 3 and cnt.opaque_id == 0
    h.ms.write_home()  # the vehicle's GPS has set home
    got = []
    for s in range(3):
        h.feed(m.MAVLink_mission_request_int_message(1, 1, s, 0))
        got.append(h.take()[0])
    assert (got[0].x, got[0].y, got[0].z, got[0].frame) == (HOME[0], HOME[1], HOME[2], 0)
    assert [g.frame for g in got[1:]] == [m.MAV_FRAME_GLOBAL_RELATIVE_ALT] * 2
    assert [(g.x, g.y, g.z) for g in got[1:]] == [(i.x, i.y, i.z) for i in items[1:]]


def test_download_empty_ardupilot_mission_reports_home_only_once_set_and_0_after_clear():
    h = Harness(ARDUPILOT)
    h.feed(m.MAVLink_mission_request_list_message(1, 1, 0))
    assert h.take()[0].count == 0  # at boot, before home is set (as real SITL)
    h.ms.write_home()
    h.feed(m.MAVLink_mission_request_list_message(1, 1, 0))
    assert h.take()[0].count == 1
    h.feed(m.MAVLink_mission_clear_all_message(1, 1, 0))
    h.take()
    h.feed(m.MAVLink_mission_request_list_message(1, 1, 0))
    assert h.take()[0].count == 0


def test_download_px4_as_stored_with_opaque_id_and_legacy_request():
    h = Harness(PX4)
    items = waypoints(2)
    upload_all(h, items)
    h.take()
    h.feed(m.MAVLink_mission_request_list_message(1, 1, 0))
    (cnt,) = h.take()
    assert cnt.count == 2 and cnt.opaque_id == mission_crc32(items)
    h.feed(m.MAVLink_mission_request_message(1, 1, 1, 0))
    (it,) = h.take()
    assert it.get_type() == "MISSION_ITEM" and it.frame == 6
    assert it.x == pytest.approx(items[1].x * 1e-7) and it.z == items[1].z
    h.feed(m.MAVLink_mission_request_int_message(1, 1, 7, 0))
    assert h.take()[0].type == m.MAV_MISSION_INVALID_SEQUENCE


def test_mission_types_are_independent_and_clear():
    h = Harness(PX4)
    for mt, n in ((0, 3), (1, 4), (2, 2)):
        upload_all(h, waypoints(n, mission_type=mt), mt)
        assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED
    assert [len(h.ms.store[t]) for t in (0, 1, 2)] == [3, 4, 2]
    h.feed(m.MAVLink_mission_clear_all_message(1, 1, 1))
    (ack,) = h.take()
    assert ack.type == m.MAV_MISSION_ACCEPTED and ack.mission_type == 1
    assert [len(h.ms.store[t]) for t in (0, 1, 2)] == [3, 0, 2]
    h.feed(count(0, 2))
    assert h.take()[0].type == m.MAV_MISSION_ACCEPTED and h.ms.store[2] == []
    h.feed(m.MAVLink_mission_clear_all_message(1, 1, m.MAV_MISSION_TYPE_ALL))
    assert h.ms.store[0] == []


def test_item_of_wrong_mission_type_is_invalid():
    h = Harness(PX4)
    h.feed(count(1, 1))
    h.take()
    h.feed(item_msg(waypoints(1)[0], mt=0))
    assert acks(h.take())[0].type == m.MAV_MISSION_INVALID


def test_set_current():
    h = Harness(PX4)
    upload_all(h, waypoints(3))
    h.take()
    h.feed(m.MAVLink_mission_set_current_message(1, 1, 2))
    assert h.ms.current_seq == 2 and h.current == [2]
    h.feed(m.MAVLink_mission_set_current_message(1, 1, 9))
    assert h.ms.current_seq == 2 and h.texts


def test_reboot_mid_transfer_loses_it_and_keeps_storage():
    h = Harness(PX4)
    old = waypoints(2)
    upload_all(h, old)
    h.take()
    new = waypoints(3, alt_m=5)
    h.feed(count(3))
    h.feed(item_msg(new[0]))
    h.ms.reboot(h.t)
    h.feed(item_msg(new[1]))
    assert h.take()[-1].get_type() == "MISSION_REQUEST_INT"  # only the pre-reboot request
    assert not h.ms.uploading and h.ms.store[0] == old


def test_lost_final_ack_is_sent_again_on_repeated_last_item():
    h = Harness(PX4)
    items = waypoints(2)
    upload_all(h, items)
    h.take()
    h.feed(item_msg(items[1]))
    (ack,) = h.take()
    assert ack.type == m.MAV_MISSION_ACCEPTED and ack.opaque_id == mission_crc32(items)


def test_same_uploader_restarting_count_restarts():
    h = Harness(PX4)
    h.feed(count(3))
    h.feed(item_msg(waypoints(3)[0]))
    h.feed(count(2))
    out = h.take()
    assert out[-1].seq == 0
    upload_all(h, waypoints(2))
    assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED
    assert len(h.ms.store[0]) == 2


def test_gcs_cancel_ends_upload():
    h = Harness(PX4)
    h.feed(count(3))
    h.feed(m.MAVLink_mission_ack_message(1, 1, m.MAV_MISSION_OPERATION_CANCELLED, 0))
    assert not h.ms.uploading


def test_legacy_mission_item_with_float_degrees_is_stored_as_degE7():
    h = Harness(ARDUPILOT)
    h.feed(count(1))
    h.take()
    h.feed(m.MAVLink_mission_item_message(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0, 47.3977420,
                                          8.5455940, 30.0, 0))
    assert acks(h.take())[-1].type == m.MAV_MISSION_ACCEPTED
    it = h.ms.store[0][0]
    assert (it.x, it.y, it.z) == (473977420, 85455940, 30.0)


def test_unknown_mission_type_unsupported():
    h = Harness(PX4)
    h.feed(count(2, 7))
    assert h.take()[0].type == m.MAV_MISSION_UNSUPPORTED
