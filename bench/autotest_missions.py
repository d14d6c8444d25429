"""ArduPilot's own autotest mission files uploaded to real SITL with ``gcs upload``: how many verify.

The corpus is ``../shared/ardupilot/autotest-missions/`` (32 ArduCopter and 58 ArduPlane QGC WPL
110 files from ArduPilot's ``Tools/autotest``; see its README).  One ArduCopter and one ArduPlane
SITL are booted (sysid 1 each, CMAC); each file, as ``uav1.waypoints`` in a folder of its own, is
uploaded to its build by ``gcs upload FILE --connect tcp:... --no-limit-check --json`` (the CLI,
in this process), then downloaded by a raw pymavlink client on the vehicle's SERIAL2 and compared
with the file read by pymavlink's ``mavwp`` (not gcs's reader) in ArduPilot's stored form
(``ap_mission``, held to these builds by tests/sitl/test_contract_stored.py).

Each file is counted as: verified (``gcs upload`` exit 0, the vehicle holds the new mission
verified) with the independent download equal or not; refused by the firmware (``vehicle refused
item N (...)``, the vehicle's own error: not ours); or a false failure (``gcs upload`` failed but
the independent download holds the file): the figure that must be 0.

    python -m bench.autotest_missions              # every file, both builds
    python -m bench.autotest_missions --build plane --limit 5
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil, mavwp  # noqa: E402

import ap_mission  # noqa: E402
from ap_mission.cnum import mulf  # noqa: E402
from gcs.app.sitl import CMAC, SitlFleet, default_folder  # noqa: E402
from gcs.cli import main as gcs_main  # noqa: E402
from gcs.mission.items import MissionItem  # noqa: E402  (a container only)

M = mavutil.mavlink
CORPUS = default_folder() / "autotest-missions"
BUILDS = ("copter", "plane")
_FIELDS = ("frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z")


def corpus_files(build: str, corpus: Path = CORPUS) -> list[Path]:
    """The corpus files of ``build`` ("copter" / "plane"), sorted by name."""
    return sorted((corpus / build).glob("*.txt"))


def file_items(path) -> list:
    """The file as pymavlink's mavwp reads it (MAVProxy's reader: a gap renumbered), as items
    with MISSION_ITEM_INT fields (x / y degE7 as MAVProxy sends them; MissionItem is only the
    container)."""
    w = mavwp.MAVWPLoader()
    w.load(str(path))
    out = []
    for i in range(w.count()):
        m = w.wp(i)
        out.append(MissionItem(i, m.frame, m.command, m.current, m.autocontinue, m.param1,
                               m.param2, m.param3, m.param4, int(round(m.x * 1e7)),
                               int(round(m.y * 1e7)), m.z))
    return out


def raw_download(url: str, sysid: int = 1, tries: int = 8) -> list:
    """The vehicle's mission by a plain pymavlink client (REQUEST_LIST, REQUEST_INT per item)."""
    conn = mavutil.mavlink_connection(url, source_system=250, source_component=191)
    try:
        conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
        count = None
        for _ in range(tries):
            conn.mav.mission_request_list_send(sysid, 1, 0)
            msg = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=2)
            if msg is not None and msg.get_srcSystem() == sysid:
                count = msg.count
                break
        if count is None:
            raise RuntimeError(f"no MISSION_COUNT from {sysid} on {url}")
        items = []
        for seq in range(count):
            for _ in range(tries):
                conn.mav.mission_request_int_send(sysid, 1, seq, 0)
                msg = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=2)
                if msg is not None and msg.seq == seq:
                    items.append(msg)
                    break
            else:
                raise RuntimeError(f"item {seq} of {sysid} not downloaded")
        conn.mav.mission_ack_send(sysid, 1, 0, 0)
        return items
    finally:
        conn.close()


def stored_diffs(sent, got, build: str) -> list[str]:
    """Where the downloaded ``got`` differs from ``sent`` in ArduPilot's stored form (item 0, the
    vehicle's home, not compared; an altitude may be its centimetre toward zero or the nearest,
    see :func:`_alts`); empty: the vehicle holds the file."""
    if len(sent) != len(got):
        return [f"{len(got)} items held, {len(sent)} in the file"]
    out = []
    for s, g in zip(sent[1:], got[1:]):
        want = ap_mission.stored(s, build)
        out += [f"seq {s.seq}: {f} {getattr(want, f)!r} != {getattr(g, f)!r}" for f in _FIELDS
                if getattr(want, f) != getattr(g, f)
                and not (f == "z" and ap_mission.has_location(s.command) and g.z in _alts(s.z))]
    return out


def _alts(z: float) -> set[float]:
    """The altitudes ArduPilot may hold for ``z``: its whole centimetre toward zero (a plain
    upload) or the nearest one (gcs sends the altitude so that the nearest is stored)."""
    cm = mulf(z, 100.0)
    return {mulf(float(c), 0.01) for c in (math.trunc(cm), round(cm))}


def upload(path: Path, url: str) -> tuple[int, dict]:
    """``gcs upload`` of one file (as ``uav1.waypoints`` in a folder of its own) to ``url``:
    (exit code, its --json document)."""
    with tempfile.TemporaryDirectory(prefix="autotest-") as d:
        f = Path(d) / "uav1.waypoints"
        shutil.copy(path, f)
        buf, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
            code = gcs_main(["upload", str(f), "--connect", url, "--no-limit-check", "--json", "-q"])
    try:
        return code, json.loads(buf.getvalue())
    except ValueError:
        return code, {"error": err.getvalue().strip().splitlines()[-1:]}


def check_file(path: Path, build: str, url: str, serial2: str) -> dict:
    """One file uploaded and checked: its row (name, verdict, message, independent diffs)."""
    code, doc = upload(path, url)
    vs = doc.get("vehicles") or [{}]
    v = vs[0]
    error = doc.get("error", "")
    message = v.get("message") or (error if isinstance(error, str) else " ".join(error))
    got = raw_download(serial2)
    diffs = stored_diffs(file_items(path), got, build)
    if code == 0 and v.get("verified"):
        verdict = "verified" if not diffs else "verified, but the download differs"
    elif "vehicle refused item" in message:
        verdict = "refused by the firmware"
    else:
        verdict = "false failure" if not diffs else "failed"
    return {"file": path.name, "verdict": verdict, "message": message, "diffs": diffs[:3],
            "notes": doc.get("notes", [])}


def run(build: str, files: list[Path], speedup: float) -> list[dict]:
    with SitlFleet(build, [1], homes=[CMAC], speedup=speedup) as fleet:
        v = fleet.by_sysid(1)
        rows = []
        for f in files:
            rows.append(check_file(f, build, v.url, v.serial_url(2)))
            r = rows[-1]
            print(f"  {build:6} {r['verdict']:24} {r['file']}"
                  + (f"  [{r['message']}]" if r["verdict"] != "verified" else "")
                  + (f"  {r['diffs']}" if r["diffs"] else "")
                  + "".join(f"\n      note: {n}" for n in r["notes"]), flush=True)
        return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", choices=BUILDS, action="append", help="default: both")
    ap.add_argument("--limit", type=int, default=0, help="first N files of each build (0: all)")
    ap.add_argument("--speedup", type=float, default=10.0)
    a = ap.parse_args(argv)
    if not CORPUS.is_dir():
        print(f"no corpus at {CORPUS}", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    totals = {}
    for build in a.build or BUILDS:
        files = corpus_files(build)[: a.limit or None]
        rows = run(build, files, a.speedup)
        counts = {}
        for r in rows:
            counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
        totals[build] = (len(rows), counts)
    print(f"load average {os.getloadavg()[0]:.1f}, {time.monotonic() - t0:.0f} s")
    for build, (n, counts) in totals.items():
        parts = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        print(f"{build}: {counts.get('verified', 0)} of {n} verified with an equal independent "
              f"download ({parts})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
