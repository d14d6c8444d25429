"""ArduPilot's own autotest mission files (the six of tests/data/autotest_missions/, source in its
README) uploaded with ``gcs upload`` to real ArduCopter / ArduPlane SITL, three at once on the
shared fleets: every one verified, and a raw pymavlink download on SERIAL2 equal to the file (read
by pymavlink's mavwp) in ArduPilot's stored form.  The whole corpus of 90 files:
``python -m bench.autotest_missions``."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bench.autotest_missions import file_items, raw_download, stored_diffs
from tests.sitl.test_sitl_upload import connects, gcs, wait_home

SUBSET = Path(__file__).resolve().parents[1] / "data" / "autotest_missions"


@pytest.mark.parametrize("fleet_name,build", [("copters", "copter"), ("planes", "plane")])
def test_autotest_missions_verify_on_sitl(request, capsys, tmp_path, fleet_name, build):
    fleet = request.getfixturevalue(fleet_name)
    files = sorted((SUBSET / build).glob("*.txt"))
    assert len(files) == 3
    for s, f in enumerate(files, start=1):
        wait_home(fleet.by_sysid(s).url, s)
        shutil.copy(f, tmp_path / f"uav{s}.waypoints")
    code, doc, err = gcs(capsys, "upload", tmp_path, *connects(fleet), "--no-limit-check")
    assert code == 0, err
    assert all(v["ok"] and v["verified"] for v in doc["vehicles"]), doc["vehicles"]
    for s, f in enumerate(files, start=1):
        got = raw_download(fleet.by_sysid(s).serial_url(2), s)
        assert stored_diffs(file_items(f), got, build) == [], f.name
    if build == "copter":  # the Weathervane file's gap, renumbered and said
        assert any("renumbered" in n for n in doc.get("notes", [])), doc.get("notes")
