"""Upload benchmark: MAVSDK vehicles behind seeded lossy relays, N mock vehicles on one port, and
three sitl_mock vehicles at several loss levels.

* ``mavsdk``: three real MAVSDK autopilots (``MissionRawServer``, fresh each trial, so they
  hold nothing), each behind its own seeded :class:`udp_relay.UdpRelay` dropping datagrams
  with the level's probability in each direction; 3 x N items.  Ours (``upload_missions``,
  verified) and MAVSDK's ground-side ``mission_raw`` uploader (no backup, no verification) on
  relays with the same seeds, each with its own mission (so a stale one cannot pass).
  Success: every vehicle accepted and holds exactly what was sent; wrong-but-accepted:
  reported accepted while the vehicle holds something else (must be 0); seconds: the
  slowest vehicle, discovery included.
* ``fleet``: N mock vehicles (ArduPilot personality, one port each) behind one routing relay
  (like mavlink-router: a message to a system goes to that system's port only), loss-free;
  ours uploads to all through the relay's one port.  Mock and relay run in a child process,
  as vehicles do.  Time to the last verified vehicle and our re-sends.
* ``mock``: three sitl_mock vehicles on one port (the mock's own loss), ours and MAVSDK's.
* ``signing``: the three signing cases (bad signature, no key, unsigned vehicle) on the mock.
* ``gone``: time to a clear failure when a vehicle is gone (silent from the start / mid-way).

    python -m bench.upload_bench --trials 10      # mavsdk, fleet, signing, gone
    python -m bench.upload_bench --quick          # 3 trials per level
    python -m bench.upload_bench --sections mavsdk --levels 30 --trials 3 --no-mavsdk --trace
                                                  # where the time goes, transfer by transfer
"""
from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import statistics
import threading
import time

from gcs.mission.items import Mission, MissionItem
from gcs.link.compare import compare_items
from gcs.link.uploader import UploadSettings, upload_missions

from sitl_mock import MockFleet

from bench.udp_relay import UdpRelay  # noqa: E402
from bench import upload_trace
from bench.mavsdk_side import MavsdkVehicle, held_by, mavsdk_upload  # noqa: E402

SYSIDS = (1, 2, 3)
FAILURES: list[str] = []  # our failed reports, printed after the table
SETTINGS = UploadSettings()  # ours in the mavsdk section (--set NAME=VALUE changes one)
def make_mission(variant: int, n: int, sysid: int | None = None) -> Mission:
    """Home at seq 0 (current=1: MAVSDK insists on exactly one current item), then waypoints
    (GLOBAL_RELATIVE_ALT_INT, degE7, metres); ``variant`` shifts the latitudes by its degE7
    (each vehicle and uploader its own mission).  ``sysid``: default ``variant``."""
    items = [MissionItem(0, 0, 16, 1, 1, 0.0, 0.0, 0.0, 0.0, 473977000, 85456000, 488.0)]
    items += [MissionItem(i, 6, 16, 0, 1, 0.0, 2.0, 0.0, math.nan,
                          473977000 + 500 * i + variant, 85456000 - 300 * i, 30.0 + 0.13 * i)
              for i in range(1, n)]
    return Mission(variant if sysid is None else sysid, tuple(items))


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


def trial_mavsdk_vehicles(loss, seed, n_items, mavsdk, timeout_s):
    """One trial on fresh MAVSDK vehicles: (ours ok, wrong, s), (MAVSDK ok, wrong, s) or None."""
    vs = {s: MavsdkVehicle(s) for s in SYSIDS}
    try:
        rows = []
        for who in ("ours", "mavsdk") if mavsdk else ("ours",):
            missions = {s: make_mission(s + (10 if who == "mavsdk" else 0), n_items, sysid=s)
                        for s in SYSIDS}
            relays = {s: UdpRelay({s: v.port}, loss_up=loss, loss_down=loss,
                                  seed=1000 * seed + s) for s, v in vs.items()}
            for r in relays.values():
                r.__enter__()
            try:
                t0 = time.monotonic()
                if who == "ours":
                    reps = upload_missions({s: r.url for s, r in relays.items()}, missions,
                                           settings=SETTINGS, max_seconds=timeout_s)
                    if upload_trace.on():
                        print(f"  {loss * 100:.0f} % trial {seed}: "
                              f"{time.monotonic() - t0:.2f} s", flush=True)
                        upload_trace.print_trial(t0, reps, SYSIDS)
                    ok = {s: reps[s].ok for s in SYSIDS}
                    FAILURES.extend(f"{loss * 100:.0f}% trial {seed} UAV {s}: "
                                    f"{reps[s].result.value} after {reps[s].seconds:.1f} s: "
                                    f"{reps[s].message}" for s in SYSIDS if not ok[s])
                else:
                    ok = mavsdk_upload(relays, missions, timeout_s)
                secs = time.monotonic() - t0
            finally:
                for r in relays.values():
                    r.close()
            held = {s: held_by(vs[s], missions[s], 2.0 if ok[s] else 0.0) for s in SYSIDS}
            wrong = sum(1 for s in SYSIDS if ok[s] and not held[s])
            rows.append((all(ok[s] and held[s] for s in SYSIDS), wrong, secs))
        return rows[0], (rows[1] if mavsdk else None)
    finally:
        for v in vs.values():
            v.close()


def _fleet_child(n, conn):
    """Child process: N mock vehicles, one port each, behind one routing relay; runs until
    told to stop.  Sends the relay's port."""
    sysids = tuple(range(1, n + 1))
    with MockFleet(sysids=sysids, personality="ardupilot", boot_no_space_s=0,
                   port_per_vehicle=True) as fleet:
        with UdpRelay(fleet.ports, route=True) as relay:
            conn.send(relay.port)
            conn.poll(600)
            conn.send({s: list(fleet.mission(s)) for s in sysids})


def trial_fleet(n, n_items, settings=None):
    """N mock vehicles on one router port, loss-free: (all verified and held, s, re-sends).
    ``settings``: our UploadSettings (default: the defaults)."""
    ours, theirs = multiprocessing.Pipe()
    child = multiprocessing.get_context("spawn").Process(target=_fleet_child, args=(n, theirs))
    child.start()
    try:
        if not ours.poll(60):
            raise RuntimeError("mock fleet did not start within 60 s")
        port = ours.recv()
        missions = {s: make_mission(s, n_items) for s in range(1, n + 1)}
        t0 = time.monotonic()
        reps = upload_missions(f"udpout:127.0.0.1:{port}", missions, max_seconds=120,
                               **({"settings": settings} if settings else {}))
        secs = time.monotonic() - t0
        ours.send("stop")
        stored = ours.recv() if ours.poll(30) else {}
        ok = all(reps[s].ok and compare_items(missions[s].items, stored.get(s, ()),
                                              ardupilot=True) == [] for s in missions)
        return ok, secs, sum(r.retries for r in reps.values())
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.terminate()


def run_level(loss, trials, n_items, personality, mavsdk, mavsdk_timeout_s, seed=0):
    rows = {"ours": [], "mavsdk": []}
    for t in range(seed, seed + trials):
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


def _print_table(title, level_rows):
    print(title)
    hdr = (f"{'loss/dir':>8} | {'ours ok':>7} {'wrong':>5} {'median s':>8} {'worst s':>8} | "
           f"{'mavsdk ok':>9} {'wrong':>5} {'median s':>8} {'worst s':>8}")
    print(hdr)
    print("-" * len(hdr))
    for loss, rows in level_rows:
        o, m = summary(rows["ours"]), summary(rows["mavsdk"])
        line = (f"{loss * 100:7.0f}% | {o['success'] * 100:6.0f}% {o['wrong']:5d} "
                f"{o['median']:8.2f} {o['worst']:8.2f} | ")
        if m:
            line += (f"{m['success'] * 100:8.0f}% {m['wrong']:5d} {m['median']:8.2f} "
                     f"{m['worst']:8.2f}")
        else:
            line += f"{'-':>9} {'-':>5} {'-':>8} {'-':>8}"
        print(line, flush=True)
    for f in FAILURES:
        print(f"  ours failed: {f}")
    FAILURES.clear()


def _levels(a, trial):
    for loss in [float(x) / 100 for x in a.levels.split(",")]:
        rows = {"ours": [], "mavsdk": []}
        for t in range(a.trials):
            o, m = trial(loss, t)
            rows["ours"].append(o)
            if m is not None:
                rows["mavsdk"].append(m)
        yield loss, rows


def signing_times(n_items=20):
    """The three signing cases against sitl_mock: (result, message, seconds) each."""
    key, other = bytes(range(32)), bytes(range(1, 33))
    m = {1: make_mission(1, n_items)}
    out = {}
    for name, vehicle_key, our_key in (("bad signature", key, other),
                                       ("no key, vehicle signs", key, None),
                                       ("key, vehicle unsigned", None, key)):
        with MockFleet(sysids=(1,), signing_key=vehicle_key) as fleet:
            t0 = time.monotonic()
            rep = upload_missions(next(iter(fleet.urls.values())), m, signing_key=our_key)[1]
            out[name] = (rep.result.value, rep.message, time.monotonic() - t0)
    return out


def _with_settings(pairs: list[str]) -> UploadSettings:
    """UploadSettings with each NAME=VALUE of ``pairs`` (the field's own type; a bad one exits)."""
    import dataclasses

    fields = {f.name: f for f in dataclasses.fields(UploadSettings)}
    changes = {}
    for pair in pairs:
        name, _, value = pair.partition("=")
        if name not in fields or not value:
            raise SystemExit(f"upload_bench: error: --set {pair!r}: not NAME=VALUE of an UploadSettings field")
        kind = type(getattr(UploadSettings(), name))
        try:
            changes[name] = value.lower() in ("1", "true", "yes") if kind is bool else kind(value)
        except ValueError:
            raise SystemExit(f"upload_bench: error: --set {pair!r}: not a {kind.__name__}") from None
    return dataclasses.replace(UploadSettings(), **changes)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", default="mavsdk,fleet,signing,gone",
                    help="comma list of mavsdk, fleet, mock, signing, gone")
    ap.add_argument("--trials", type=int, default=10, help="trials per loss level")
    ap.add_argument("--quick", action="store_true", help="3 trials per level")
    ap.add_argument("--items", type=int, default=200, help="items per vehicle")
    ap.add_argument("--levels", default="0,10,20,30", help="loss per direction, percent")
    ap.add_argument("--fleet", default="3,10,30,50", help="vehicle counts of the fleet section")
    ap.add_argument("--fleet-items", type=int, default=20, help="items per fleet vehicle")
    ap.add_argument("--fleet-trials", type=int, default=3, help="trials per vehicle count")
    ap.add_argument("--personality", default="ardupilot", choices=["ardupilot", "px4"])
    ap.add_argument("--no-mavsdk", action="store_true", help="skip MAVSDK's uploader")
    ap.add_argument("--mavsdk-timeout", type=float, default=60.0,
                    help="seconds before a trial counts as failed (ours and MAVSDK's)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="one of our UploadSettings for the mavsdk section, e.g. window=16 (repeatable)")
    ap.add_argument("--trace", action="store_true",
                    help="mavsdk section: print each transfer's time and re-sends per trial")
    return ap


def main(argv=None):
    a = _parser().parse_args(argv)
    if a.set:
        global SETTINGS
        SETTINGS = _with_settings(a.set)
    if a.trace:
        upload_trace.install()
    if a.quick:
        a.trials = 3
    sections = set(a.sections.split(","))
    print(f"machine: {os.cpu_count()} cores, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} at the start")
    if "mavsdk" in sections:
        _print_table(f"MAVSDK vehicles (MissionRawServer, fresh each trial), one seeded lossy "
                     f"relay each, 3 x {a.items} items, {a.trials} trials/level; seconds: the "
                     f"slowest vehicle",
                     _levels(a, lambda loss, t: trial_mavsdk_vehicles(
                         loss, t, a.items, not a.no_mavsdk, a.mavsdk_timeout)))
    if "fleet" in sections:
        print(f"N mock vehicles (ardupilot) on one routing relay port, loss-free, "
              f"{a.fleet_items} items each, {a.fleet_trials} trials: all verified?, seconds to "
              f"the last, our re-sends")
        for n in [int(x) for x in a.fleet.split(",")]:
            rows = [trial_fleet(n, a.fleet_items) for _ in range(a.fleet_trials)]
            secs = [r[1] for r in rows]
            print(f"N = {n:3d}: ok {sum(r[0] for r in rows)}/{len(rows)}, median "
                  f"{statistics.median(secs):.2f} s, worst {max(secs):.2f} s, "
                  f"{statistics.median(secs) / n * 1000:.1f} ms per vehicle, re-sends "
                  f"{[r[2] for r in rows]}", flush=True)
    if "mock" in sections:
        _print_table(f"3 sitl_mock vehicles ({a.personality}) on one port, the mock's own loss, "
                     f"3 x {a.items} items",
                     _levels(a, lambda loss, t: _mock_trial(loss, t, a)))
    if "signing" in sections:
        for name, (res, msg, secs) in signing_times().items():
            print(f"signing, {name}: {res} after {secs:.2f} s (target <= 2 s): {msg}", flush=True)
    if "gone" in sections:
        absent, mid = gone_times(a.personality, a.items)
        print(f"vehicle gone from the start: {absent[0]} after {absent[1]:.2f} s (target < 10 s)")
        print(f"vehicle silent mid-upload:   {mid[0]} after {mid[1]:.2f} s (target < 10 s)")


def _mock_trial(loss, t, a):
    rows = run_level(loss, 1, a.items, a.personality, not a.no_mavsdk, a.mavsdk_timeout, seed=t)
    return rows["ours"][0], (rows["mavsdk"][0] if rows["mavsdk"] else None)


if __name__ == "__main__":
    main()
