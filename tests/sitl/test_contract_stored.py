"""Contract: ap_mission (ArduPilot's stored form, derived from AP_Mission's source) against the
real ArduCopter / ArduPlane SITL and the mock, with one set of assertions.

Every command ArduPilot stores in a mission, uploaded once per backend in one mission with
params that show the storage (tests/support/stored_cases.py) by the raw pymavlink client, then
downloaded: each item must read back exactly as :func:`ap_mission.stored` says.  Each refusal
the model predicts must be the vehicle's own MISSION_ACK.  The SITL fleets are the shared
package-scoped ones (booted once for tests/sitl).
"""
from __future__ import annotations

import ap_mission
from gcs.mission.items import MissionItem
from tests.support.contract_client import M, ContractClient, backend  # noqa: F401
from tests.support.stored_cases import REFUSED, every_command

FIELDS = ("frame", "command", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z")


def _client(b) -> ContractClient:
    c = ContractClient(b.urls[0], 1)
    assert c.wait_heartbeat() is not None, f"no HEARTBEAT on {b.urls[0]}"
    c.wait_ready()
    return c


def _tuple(it):
    return tuple(getattr(it, f) for f in ("seq", "frame", "command", "current", "autocontinue",
                                          "param1", "param2", "param3", "param4", "x", "y", "z"))


def stored_differences(sent, got, build) -> list[str]:
    """Fields of each downloaded item (seq >= 1) that differ from the model's stored form."""
    out = []
    for s, g in zip(sent[1:], got[1:]):
        want = ap_mission.stored(s, build)
        for f in FIELDS:
            w, h = getattr(want, f), getattr(g, f)
            if not (w == h or (w != w and h != h)):
                out.append(f"seq {s.seq} cmd {s.command}: {f} sent "
                           f"{getattr(s, f)!r} model {w!r} vehicle {h!r}")
    return out


def test_every_stored_command_reads_back_as_the_model_says(backend):
    sent = every_command(backend.kind)
    with _client(backend) as c:
        ack, _ = c.upload([_tuple(it) for it in sent])
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED, ack
        got = [MissionItem.from_message(m) for m in c.download()]
    assert len(got) == len(sent)
    assert stored_differences(sent, got, backend.kind) == []


def test_each_refused_item_gets_the_vehicles_own_error(backend):
    home = every_command(backend.kind)[0]
    wrong = []
    with _client(backend) as c:
        for name, bad, builds, result in REFUSED:
            if backend.kind not in builds:
                continue
            assert ap_mission.refusal(bad, backend.kind, count=2) == result, name
            ack, _ = c.upload([_tuple(home), _tuple(bad)])
            if ack is None or ack.type != result:
                wrong.append(f"{name}: {ap_mission.result_name(ack.type) if ack else 'no ACK'}, "
                             f"model {ap_mission.result_name(result)}")
    assert wrong == []
