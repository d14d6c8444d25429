"""Upload benchmark: three sitl_mock vehicles x N items at several loss levels per direction.

For each loss level and trial (a fresh MockFleet seeded with the trial number): our
``upload_missions`` and, for comparison, MAVSDK's ground-side ``mission_raw`` uploader against
the same mock.  Reported: success rate (all three vehicles accepted and stored exactly what was
sent), missions wrong-but-accepted (reported accepted while the vehicle stores something else:
must be 0), median and worst seconds per trial, MAVSDK's median / ours.  Then the time to a
clear failure when a vehicle is gone (silent from the start, and silent mid-upload).

    python bench/upload_bench.py --quick          # 3 trials per level
    python bench/upload_bench.py --trials 100     # the full run (long)
"""
from __future__ import annotations

import argparse
import math
import statistics
import threading
import time

from gcs.mission.items import Mission, MissionItem
from gcs.link.compare import compare_items
from gcs.link.uploader import upload_missions

from sitl_mock import MockFleet

SYSIDS = (1, 2, 3)


def make_mission(sysid: int, n: int) -> Mission:
    """Home at seq 0 (current=1: MAVSDK insists on exactly one current item), then waypoints
    (GLOBAL_RELATIVE_ALT_INT, degE7, metres)."""
    items = [MissionItem(0, 0, 16, 1, 1, 0.0, 0.0, 0.0, 0.0, 473977000, 85456000, 488.0)]
    items += [MissionItem(i, 6, 16, 0, 1, 0.0, 2.0, 0.0, math.nan, 473977000 + 500 * i + sysid,
                          85456000 - 300 * i, 30.0 + 0.13 * i) for i in range(1, n)]
    return Mission(sysid, tuple(items))


def stored_ok(fleet, sysid, mission, personality) -> bool:
    return compare_items(mission.items, fleet.mission(sysid),
                         ardupilot=personality == "ardupilot") == []


def trial_ours(fleet, missions, personality):
    url = next(iter(fleet.urls.values()))
    t0 = time.monotonic()
    reps = upload_missions(url, missions, max_seconds=300)
    secs = time.monotonic() - t0
    ok = [reps[s].ok for s in SYSIDS]
    stored = [stored_ok(fleet, s, missions[s], personality) for s in SYSIDS]
    wrong = sum(1 for a, b in zip(ok, stored) if a and not b)
    return all(a and b for a, b in zip(ok, stored)), wrong, secs


def trial_mavsdk(fleet, missions, personality, timeout_s):
    """MAVSDK's ground station uploads the same missions (one Mavsdk instance, three systems)."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionItem as MItem, MissionRaw, MissionRawResult

    port = next(iter(fleet.ports.values()))
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    m = Mavsdk(cfg)
    try:
        m.add_any_connection(f"udpout://127.0.0.1:{port}")
        t0 = time.monotonic()
        deadline = t0 + timeout_s
        systems = {}
        while time.monotonic() < deadline and len(systems) < len(SYSIDS):
            for sys_ in m.get_systems():
                sid = sys_.get_system_id()
                if sid in SYSIDS and sid not in systems and sys_.has_autopilot():
                    systems[sid] = sys_
            time.sleep(0.01)
        results, done = {}, threading.Event()
        lock = threading.Lock()
        plugins = {}
        for sid, sys_ in systems.items():
            plugins[sid] = MissionRaw(sys_)
            items = [MItem(it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                           it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type)
                     for it in missions[sid].items]

            def cb(result, _ud, sid=sid):
                with lock:
                    results[sid] = result
                    if len(results) == len(systems):
                        done.set()
            plugins[sid].upload_mission_async(items, cb)
        if systems:
            done.wait(max(0.0, deadline - time.monotonic()))
        secs = time.monotonic() - t0
        ok = [results.get(s) == MissionRawResult.SUCCESS for s in SYSIDS]
        stored = [stored_ok(fleet, s, missions[s], personality) for s in SYSIDS]
        wrong = sum(1 for a, b in zip(ok, stored) if a and not b)
        for p in plugins.values():
            try:
                p.cancel_mission_upload()
            except Exception:  # noqa: BLE001 (already finished)
                pass
        return all(a and b for a, b in zip(ok, stored)), wrong, secs
    finally:
        m.destroy()


def run_level(loss, trials, n_items, personality, mavsdk, mavsdk_timeout_s):
    rows = {"ours": [], "mavsdk": []}
    for t in range(trials):
        missions = {s: make_mission(s, n_items) for s in SYSIDS}
        with MockFleet(sysids=SYSIDS, personality=personality, seed=t) as fleet:
            fleet.set_faults(None, loss=loss)
            rows["ours"].append(trial_ours(fleet, missions, personality))
        if mavsdk:
            with MockFleet(sysids=SYSIDS, personality=personality, seed=t) as fleet:
                fleet.set_faults(None, loss=loss)
                rows["mavsdk"].append(trial_mavsdk(fleet, missions, personality,
                                                   mavsdk_timeout_s))
    return rows


def summary(rows):
    if not rows:
        return None
    secs = [r[2] for r in rows]
    return dict(success=sum(r[0] for r in rows) / len(rows), wrong=sum(r[1] for r in rows),
                median=statistics.median(secs), worst=max(secs), n=len(rows))


def gone_times(personality, n_items):
    """Seconds to a clear failure: vehicle 3 silent from the start; vehicle 1 silent mid-way."""
    missions = {s: make_mission(s, n_items) for s in SYSIDS}
    with MockFleet(sysids=SYSIDS, personality=personality) as fleet:
        fleet.set_faults(3, silent=True)
        reps = upload_missions(next(iter(fleet.urls.values())), missions)
        absent = (reps[3].result.value, reps[3].seconds)
    with MockFleet(sysids=(1,), personality=personality) as fleet:
        def progress(sysid, done, total):
            if done == n_items // 2:
                fleet.set_faults(1, silent=True)
        t0 = time.monotonic()
        rep = upload_missions(next(iter(fleet.urls.values())), {1: missions[1]},
                              progress=progress)[1]
        mid = (rep.result.value, time.monotonic() - t0)
    return absent, mid


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100, help="trials per loss level")
    ap.add_argument("--quick", action="store_true", help="3 trials per level")
    ap.add_argument("--items", type=int, default=200, help="items per vehicle")
    ap.add_argument("--levels", default="0,10,20,30", help="loss per direction, percent")
    ap.add_argument("--personality", default="ardupilot", choices=["ardupilot", "px4"])
    ap.add_argument("--no-mavsdk", action="store_true", help="skip MAVSDK's uploader")
    ap.add_argument("--mavsdk-timeout", type=float, default=120.0,
                    help="seconds before a MAVSDK trial counts as failed")
    a = ap.parse_args(argv)
    trials = 3 if a.quick else a.trials
    levels = [float(x) / 100 for x in a.levels.split(",")]
    print(f"3 vehicles x {a.items} items, personality {a.personality}, {trials} trials/level, "
          f"one UDP port (router topology)")
    hdr = (f"{'loss/dir':>8} | {'ours ok':>7} {'wrong':>5} {'median s':>8} {'worst s':>8} | "
           f"{'mavsdk ok':>9} {'wrong':>5} {'median s':>8} {'worst s':>8} | {'mavsdk/ours':>11}")
    print(hdr)
    print("-" * len(hdr))
    for loss in levels:
        rows = run_level(loss, trials, a.items, a.personality, not a.no_mavsdk,
                         a.mavsdk_timeout)
        o, m = summary(rows["ours"]), summary(rows["mavsdk"])
        line = (f"{loss * 100:7.0f}% | {o['success'] * 100:6.0f}% {o['wrong']:5d} "
                f"{o['median']:8.2f} {o['worst']:8.2f} | ")
        if m:
            line += (f"{m['success'] * 100:8.0f}% {m['wrong']:5d} {m['median']:8.2f} "
                     f"{m['worst']:8.2f} | {m['median'] / o['median']:10.1f}x")
        else:
            line += f"{'-':>9} {'-':>5} {'-':>8} {'-':>8} | {'-':>11}"
        print(line, flush=True)
    absent, mid = gone_times(a.personality, a.items)
    print(f"vehicle gone from the start: {absent[0]} after {absent[1]:.2f} s (target < 10 s)")
    print(f"vehicle silent mid-upload:   {mid[0]} after {mid[1]:.2f} s (target < 10 s)")


if __name__ == "__main__":
    main()
