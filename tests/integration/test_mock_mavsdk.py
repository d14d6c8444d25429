"""MAVSDK (an independent MAVLink implementation, ground side mission_raw) against sitl_mock."""
import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.mission_raw.mission_raw import (MissionItem, MissionRaw,  # noqa: E402
                                                    MissionRawError)

from sitl_mock import MockFleet  # noqa: E402
from sitl_mock._mav import mavlink2 as m  # noqa: E402
from sitl_mock.testing import waypoints  # noqa: E402

FIELDS = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3",
          "param4", "x", "y", "z", "mission_type")


def to_mavsdk(items):
    return [MissionItem(*(int(i.seq == 0) if f == "current" else getattr(i, f) for f in FIELDS))
            for i in items]


def fields(it):
    return tuple(getattr(it, f) for f in FIELDS)


def with_retries(op, tries):
    """Run a MAVSDK operation, repeating it after a MissionRawError TIMEOUT (as a user would).

    MAVSDK's uploader never re-sends the last item when the vehicle's final MISSION_ACK is
    lost (it waits for a re-request that a real vehicle does not send after accepting), so at
    20 % loss about one upload in five times out although the vehicle stored the mission.
    Returns (result, attempts used)."""
    for attempt in range(1, tries + 1):
        try:
            return op(), attempt
        except MissionRawError as exc:
            if "TIMEOUT" not in str(exc) or attempt == tries:
                raise
    raise AssertionError("unreachable")


@pytest.fixture
def gcs():
    made = []

    def connect(port, timeout=5.0):
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        made.append(sdk)
        sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = sdk.first_autopilot(timeout)
        assert system is not None, "MAVSDK did not discover the mock"
        return MissionRaw(system)

    yield connect
    for sdk in made:
        sdk.destroy()


@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
@pytest.mark.parametrize("loss", [0.0, 0.2])
def test_mavsdk_uploads_and_downloads(gcs, personality, loss):
    # ArduPilot re-requests every ~1 s; 0.3 s here keeps the lossy case short
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality=personality, seed=11,
                   re_request_s=0.3 if personality == "ardupilot" else None) as fleet:
        mr = gcs(fleet.ports[1])
        fleet.set_faults(1, "both", loss=loss)
        items = waypoints(6 if loss else 12)
        sent = to_mavsdk(items)
        tries = 6 if loss else 1
        with_retries(lambda: mr.upload_mission(sent), tries)  # MissionRawError unless SUCCESS
        stored = fleet.mission(1)
        assert [fields(s) for s in stored] == [fields(s) for s in sent]
        got, _ = with_retries(mr.download_mission, tries)
        want = fleet.mission(1, as_reported=True)
        assert [fields(g) for g in got] == [fields(w) for w in want]
        if personality == "px4":
            assert [fields(g) for g in got] == [fields(s) for s in sent]
        else:  # seq 0 is home, frames reported without _INT
            assert got[0].x == round(fleet.state(1)["home"][0] * 1e7)
            assert {g.frame for g in got[1:]} == {m.MAV_FRAME_GLOBAL_RELATIVE_ALT}
        if loss:
            st = fleet.stats(1)
            assert st["to_gcs"]["dropped"] > 0 and st["from_gcs"]["dropped"] > 0


def test_mavsdk_sees_no_space_as_an_error(gcs):
    with MockFleet(boot_no_space_s=0, sysids=(1,), personality="px4", capacity=3) as fleet:
        mr = gcs(fleet.ports[1])
        with pytest.raises(MissionRawError):
            mr.upload_mission(to_mavsdk(waypoints(4)))
        assert fleet.mission(1) == []
