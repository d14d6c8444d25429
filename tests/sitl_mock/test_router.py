"""The router: each datagram parsed once, routed by target_system, with what each vehicle sees
(its counters, its pipe's counters and random draws) as if every vehicle had looked."""
from types import SimpleNamespace

from sitl_mock import PX4, FlightParams, MockVehicle
from sitl_mock import router as router_mod
from sitl_mock._mav import MAVLink, mavlink2 as m
from sitl_mock.clock import VehicleClock
from sitl_mock.faults import FaultSettings, FaultyPipe
from sitl_mock.router import Router, audience

HOME = (47.397742, 8.545594, 488.0)
ENC = MAVLink(None, srcSystem=255, srcComponent=190)


def fleet_of(sysids, faults=None):
    sent = {s: [] for s in sysids}
    parser = MAVLink(None)
    vehicles, from_gcs, to_gcs = {}, {}, {}
    for s in sysids:
        to_gcs[s] = FaultyPipe(lambda d, s=s: sent[s].extend(parser.parse_buffer(d) or []), f"0/{s}/to")
        vehicles[s] = MockVehicle(s, PX4, 100, HOME, 1.0, None, FlightParams(),
                                  lambda d, s=s: to_gcs[s].offer(d, 0.0), 0.0)
        from_gcs[s] = FaultyPipe(lambda msgs, v=vehicles[s]: v.accept(msgs, 0.0), f"0/{s}/from",
                                 (faults or {}).get(s))
    ep = SimpleNamespace(port_index=0, vehicles=list(sysids))
    return Router(vehicles, from_gcs, to_gcs, [], VehicleClock(lambda: 0.0)), ep, sent


def test_parsed_once_and_only_the_target_answers(monkeypatch):
    r, ep, sent = fleet_of((1, 2, 3))
    calls = []
    real = router_mod.parse_datagram
    monkeypatch.setattr(router_mod, "parse_datagram", lambda d: calls.append(d) or real(d))
    r.route(ep, m.MAVLink_mission_request_list_message(2, 1, 0).pack(ENC), 0.0)
    assert len(calls) == 1
    assert [x.get_type() for x in sent[2]] == ["MISSION_COUNT"] and not sent[1] and not sent[3]
    for s in (1, 3):
        assert r.vehicles[s].link.ignored_other_target == 1 and r.vehicles[s].link.received == 0
    assert r.vehicles[2].link.received == 1
    for s in (1, 2, 3):  # every pipe counted the datagram, as if offered
        st = r.from_gcs[s].stats
        assert (st.offered, st.delivered) == (1, 1)
        assert r.vehicles[s].contact_sim_s is not None  # any datagram is a first contact


def test_broadcast_and_untargeted_go_to_all_other_components_to_none():
    r, ep, sent = fleet_of((1, 2))
    r.route(ep, m.MAVLink_command_long_message(0, 0, m.MAV_CMD_REQUEST_MESSAGE, 0,
                                               m.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0).pack(ENC), 0.0)
    assert all("AUTOPILOT_VERSION" in [x.get_type() for x in sent[s]] for s in (1, 2))
    hb = m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    r.route(ep, hb.pack(ENC), 0.0)
    assert all(r.vehicles[s].link.received == 2 for s in (1, 2))
    assert audience([m.MAVLink_mission_request_list_message(2, 154, 0)]) == (False, set())


def test_a_faulty_pipe_still_draws_for_every_datagram():
    """With faults the vehicle's own pipe sees every datagram (its random draws, hence which
    datagrams it loses, are those of a vehicle that looked at everything)."""
    lossy = FaultSettings(loss=0.5)
    r, ep, sent = fleet_of((1, 2), faults={1: lossy})
    ref = FaultyPipe(lambda d: None, "0/1/from", lossy)
    for k in range(40):
        data = m.MAVLink_mission_request_list_message(2 if k % 2 else 1, 1, 0).pack(ENC)
        r.route(ep, data, 0.0)
        ref.offer(data, 0.0)
    assert r.from_gcs[1].stats == ref.stats and ref.stats.dropped > 0
    assert r.from_gcs[2].stats.offered == 40
