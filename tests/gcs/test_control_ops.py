"""One command to one vehicle (gcs.link.command_op) on fake time, with scripted vehicle replies:
lost ACKs, DENIED, TEMPORARILY_REJECTED, IN_PROGRESS, a vehicle that never answers, a mode
confirmed (or contradicted) by HEARTBEAT.  Every reply is packed and parsed by pymavlink, so it
carries a real header (source system and component); times are seconds of a fake clock."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.link.command_op import CommandOp, CommandSettings, CommandState, ModeOp, drive, feed

S = CommandSettings()
GUIDED, STABILIZE = 4, 0  # ArduCopter's custom_mode numbers (pymavlink's mode_mapping_acm)


def wire(msg, sysid=1, comp=mav.MAV_COMP_ID_AUTOPILOT1):
    """``msg`` as system ``sysid`` component ``comp`` sends it, parsed back."""
    buf = msg.pack(mav.MAVLink(None, srcSystem=sysid, srcComponent=comp))
    out = mav.MAVLink(None).parse_buffer(buf)
    assert out and len(out) == 1
    return out[0]


def ack(command, result, **kw):
    return wire(mav.MAVLink_command_ack_message(command, result, 0, 0, 255, 190), **kw)


def heartbeat(custom_mode, **kw):
    return wire(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                              mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode, 3, 3), **kw)


ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM


def arm():
    return CommandOp(1, ARM, [1], "arm")


def run_until(op, t_end, step=0.01, t0=0.0, replies=None):
    """Poll ``op`` every ``step`` s of fake time from ``t0`` to ``t_end``; ``replies(msg, t)``
    answers each send (a list of messages to feed back).  Returns the send times."""
    sent, i = [], 0
    while (t := round(t0 + i * step, 6)) <= t_end and not op.done:
        for m in op.poll(t):
            sent.append(t)
            for r in (replies(m, t) if replies else []):
                op.on_message(r, t)
        i += 1
    return sent


def test_accepted_at_once_one_send_to_the_autopilot_component():
    op = arm()
    out = op.start(0.0)
    assert [m.get_type() for m in out] == ["COMMAND_LONG"]
    m = out[0]
    assert (m.target_system, m.target_component, m.command, m.confirmation, m.param1) == \
        (1, mav.MAV_COMP_ID_AUTOPILOT1, ARM, 0, 1.0)
    op.on_message(ack(ARM, mav.MAV_RESULT_ACCEPTED), 0.02)
    assert op.done and op.ok and op.attempts == 1 and op.mav_result == mav.MAV_RESULT_ACCEPTED
    assert op.poll(10.0) == []


def test_lost_acks_resent_every_retry_s_with_confirmation_counting_up():
    op = arm()
    sent = [0.0]
    op.start(0.0)
    confirmations = []

    def vehicle(m, t):  # the first two ACKs are lost, the third arrives
        confirmations.append(m.confirmation)
        return [ack(ARM, mav.MAV_RESULT_ACCEPTED)] if len(confirmations) == 2 else []
    sent += run_until(op, 5.0, replies=vehicle)
    assert op.ok and op.attempts == 3
    assert sent == [0.0, 0.5, 1.0] and confirmations == [1, 2]


def test_a_vehicle_that_never_answers_ends_unanswered_after_the_attempts():
    op = arm()
    op.start(0.0)
    sent = [0.0] + run_until(op, 60.0)
    assert op.done and not op.ok and op.unanswered and op.mav_result is None
    assert op.message == f"no COMMAND_ACK to arm after {S.attempts} attempts"
    assert len(sent) == S.attempts and sent[-1] == pytest.approx((S.attempts - 1) * S.retry_s)
    assert op.poll(100.0) == []  # nothing more once ended


@pytest.mark.parametrize("result,name", [(mav.MAV_RESULT_DENIED, "DENIED"), (mav.MAV_RESULT_FAILED, "FAILED"),
                                         (mav.MAV_RESULT_UNSUPPORTED, "UNSUPPORTED")])
def test_a_refusal_ends_it_at_once_named(result, name):
    op = arm()
    op.start(0.0)
    op.on_message(ack(ARM, result), 0.05)
    assert op.done and not op.ok and not op.unanswered and op.message == f"arm refused ({name})"
    assert run_until(op, 10.0) == []


def test_temporarily_rejected_is_tried_again_after_the_busy_wait():
    op = arm()
    op.start(0.0)
    op.on_message(ack(ARM, mav.MAV_RESULT_TEMPORARILY_REJECTED), 0.05)
    assert not op.done and op.state is CommandState.BUSY
    sent = run_until(op, 3.0, t0=0.06, replies=lambda m, t: [ack(ARM, mav.MAV_RESULT_ACCEPTED)])
    assert sent == [pytest.approx(0.05 + S.busy_retry_s, abs=0.011)]  # not at the 0.5 s re-send
    assert op.ok and op.attempts == 2


def test_always_temporarily_rejected_is_a_refusal_after_the_attempts():
    op = arm()
    op.start(0.0)
    op.on_message(ack(ARM, mav.MAV_RESULT_TEMPORARILY_REJECTED), 0.0)
    run_until(op, 60.0, replies=lambda m, t: [ack(ARM, mav.MAV_RESULT_TEMPORARILY_REJECTED)])
    assert op.done and not op.ok and not op.unanswered
    assert op.message == f"arm refused (TEMPORARILY_REJECTED after {S.attempts} attempts)"


def test_in_progress_waits_for_the_final_ack_without_resending():
    op = arm()
    op.start(0.0)
    op.on_message(ack(ARM, mav.MAV_RESULT_IN_PROGRESS), 0.1)
    assert run_until(op, 0.1 + S.in_progress_s - 0.02, t0=0.1) == []  # silent well past retry_s
    op.on_message(ack(ARM, mav.MAV_RESULT_ACCEPTED), 2.0)
    assert op.ok and op.attempts == 1


def test_in_progress_then_silence_is_resent_and_ends_unanswered():
    op = arm()
    op.start(0.0)
    op.on_message(ack(ARM, mav.MAV_RESULT_IN_PROGRESS), 0.0)
    sent = run_until(op, 60.0, replies=lambda m, t: [ack(ARM, mav.MAV_RESULT_IN_PROGRESS)])
    assert sent[0] == pytest.approx(S.in_progress_s) and len(sent) == S.attempts - 1
    assert op.unanswered and op.message == f"arm: no final COMMAND_ACK after IN_PROGRESS ({S.attempts} attempts)"


def test_acks_of_another_command_component_or_before_the_start_are_ignored():
    op = arm()
    op.on_message(ack(ARM, mav.MAV_RESULT_ACCEPTED), 0.0)  # before anything was sent
    assert op.state is CommandState.IDLE
    op.start(0.0)
    op.on_message(ack(mav.MAV_CMD_MISSION_START, mav.MAV_RESULT_ACCEPTED), 0.01)
    op.on_message(ack(ARM, mav.MAV_RESULT_ACCEPTED, comp=mav.MAV_COMP_ID_CAMERA), 0.02)
    assert not op.done
    op.on_message(ack(ARM, mav.MAV_RESULT_ACCEPTED), 0.03)
    assert op.ok


# ------------------------------------------------------------------------------- ModeOp ----

def guided(confirm=True):
    return ModeOp(1, mav.MAV_TYPE_QUADROTOR, "GUIDED", confirm=confirm)


def test_mode_command_carries_the_custom_mode_by_name():
    m = guided().start(0.0)[0]
    assert (m.command, m.param1, m.param2) == (mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
    with pytest.raises(ValueError, match="no mode WARP"):
        ModeOp(1, mav.MAV_TYPE_QUADROTOR, "WARP")


def test_mode_confirmed_by_heartbeat_when_its_ack_is_lost():
    op = guided()
    op.start(0.0)
    op.on_message(heartbeat(STABILIZE), 0.1)  # sent before the switch
    assert not op.done
    op.on_message(heartbeat(GUIDED), 0.3)
    assert op.done and op.ok and op.confirmed and op.attempts == 1


def test_mode_accepted_then_heartbeat_in_another_mode_resends_then_confirms():
    op = guided()
    op.start(0.0)
    op.on_message(ack(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED), 0.02)
    assert op.state is CommandState.CONFIRM and not op.done
    assert op.on_message(heartbeat(STABILIZE), 0.3) == []  # it did not take the mode
    out = op.poll(0.3)  # the re-send is due at once, before retry_s
    assert [m.get_type() for m in out] == ["COMMAND_LONG"] and out[0].confirmation == 1
    op.on_message(ack(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED), 0.52)
    op.on_message(heartbeat(GUIDED), 0.9)
    assert op.ok and op.confirmed and op.attempts == 2


def test_mode_accepted_but_never_shown_fails_after_the_attempts():
    op = guided()
    op.start(0.0)
    t = 0.0
    while not op.done and t < 10.0:  # every send ACCEPTED, every HEARTBEAT after it STABILIZE
        t += 0.1
        op.on_message(ack(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED), t)
        op.on_message(heartbeat(STABILIZE), t)
        op.poll(t)
    assert op.done and not op.ok and not op.confirmed
    assert op.message == "mode GUIDED accepted, but HEARTBEAT shows mode STABILIZE"
    assert op.attempts == S.attempts


def test_mode_accepted_without_a_heartbeat_is_resent_after_confirm_s_then_fails():
    op = guided()
    op.start(0.0)
    op.on_message(ack(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED), 0.05)
    assert run_until(op, 0.05 + S.confirm_s - 0.01, t0=0.05) == [] and not op.done  # no 0.5 s re-send
    sent = run_until(op, 60.0, t0=0.05 + S.confirm_s,
                     replies=lambda m, t: [ack(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED)])
    assert sent[0] == pytest.approx(0.05 + S.confirm_s) and len(sent) == S.attempts - 1
    assert op.done and not op.ok and not op.unanswered
    assert op.message == f"mode GUIDED accepted, but no HEARTBEAT showed it within {S.confirm_s:g} s"


def test_mode_without_confirm_ends_on_its_ack():
    op = guided(confirm=False)
    op.start(0.0)
    op.on_message(ack(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED), 0.05)
    assert op.ok and not op.confirmed


def test_px4_mode_by_main_and_sub_mode_confirmed_by_its_custom_mode():
    """PX4 numbers its modes as main and sub mode (pymavlink's px4_map), and its HEARTBEAT
    custom_mode is main << 16 | sub << 24 (px4_custom_mode.h)."""
    from pymavlink import mavutil

    _, main, sub = mavutil.px4_map["LOITER"]
    op = ModeOp(1, mav.MAV_TYPE_FIXED_WING, "LOITER", autopilot=mav.MAV_AUTOPILOT_PX4)
    m = op.start(0.0)[0]
    assert (m.command, m.param1, m.param2, m.param3) == (mav.MAV_CMD_DO_SET_MODE,
                                                         mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
    op.on_message(heartbeat(main << 16 | sub << 24), 0.2)
    assert op.ok and op.confirmed


# ------------------------------------------------------------- COMMAND_INT, the result ----

def test_command_int_sends_the_frame_and_degE7():
    op = CommandOp(3, mav.MAV_CMD_DO_REPOSITION, [-1.0, mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, 0.0,
                                                  -35.1234567, 149.7654321, 120.0], "hold",
                   frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    m = op.start(0.0)[0]
    assert m.get_type() == "COMMAND_INT" and m.frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert (m.target_system, m.command, m.param2) == (3, mav.MAV_CMD_DO_REPOSITION,
                                                      mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE)
    assert (m.x, m.y, m.z) == (-351234567, 1497654321, 120.0)


def test_the_result_enum_says_accepted_refused_or_unanswered():
    from gcs.link.results import UploadResult

    ok, refused, silent = arm(), arm(), arm()
    for op in (ok, refused, silent):
        op.start(0.0)
    ok.on_message(ack(ARM, mav.MAV_RESULT_ACCEPTED), 0.1)
    refused.on_message(ack(ARM, mav.MAV_RESULT_FAILED), 0.1)
    run_until(silent, 10.0)
    assert (ok.result, refused.result, silent.result) == (UploadResult.ACCEPTED, UploadResult.DENIED,
                                                          UploadResult.TIMEOUT)
    assert (ok.retries, silent.retries) == (0, S.attempts - 1)
    late = arm()
    late.start(0.0)
    late.expire(1.0, "gave up after 1 s")
    assert late.done and late.unanswered and late.result is UploadResult.TIMEOUT


# ------------------------------------------------------------------------ drive / feed ----

def test_queue_runs_one_op_at_a_time_in_order():
    q = [arm(), CommandOp(1, mav.MAV_CMD_MISSION_START, [0, 0], "mission start")]
    ended = []
    out = drive(q, 0.0, lambda op, t: ended.append((op.what, t)))
    assert [m.command for m in out] == [ARM]  # the second waits for the first
    assert drive(q, 0.1, lambda op, t: ended.append(op.what)) == []
    feed(q, ack(ARM, mav.MAV_RESULT_ACCEPTED), 0.2, lambda op, t: ended.append((op.what, t)))
    assert ended == [("arm", 0.2)] and len(q) == 1
    out = drive(q, 0.21, lambda op, t: ended.append((op.what, t)))
    assert [m.command for m in out] == [mav.MAV_CMD_MISSION_START]
