"""Stops and the operator's commands on real ArduCopter SITL (the package's shared fleet).  A replay
of copter 1 stopped by SIGINT (--on-stop loiter) and the next replay joining it, stopped by
SIGTERM (--on-stop rtl).  Then, on all three, airborne
(started by an independent pymavlink ground station on each vehicle's SERIAL1), ``gcs loiter``
holds all three, ``gcs rtl`` brings two home and ``gcs land`` lands the third where it is (60 m or more out), each
confirmed by the vehicle; the independent station sees the modes, then each one landed and
disarmed (the two at home).  The fleet is left on the ground, disarmed.  Every wait is bounded
by the vehicles' own time (and a wall bound for a starved machine)."""
from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pymap3d
from pymavlink import mavutil

from tests.sitl.test_contract_home_rtl import WALL_S, _airborne, _home
from tests.support.cli_helpers import SMALL_TOML, run
from tests.support.contract_client import CMAC, M, ContractClient

LAND_S = 300.0  # s of the vehicle's own time for an RTL from 300 m or a landing from 30 m
COPTER = {"LOITER": 5, "RTL": 6, "LAND": 9}


def _mode_seen(c: ContractClient, mode: int) -> bool:
    return c.recv("HEARTBEAT", 10.0, lambda h: h.get_srcComponent() == 1 and h.custom_mode == mode) is not None


def _landed(c: ContractClient):
    """The first position after the vehicle reports itself disarmed (None past LAND_S of its time)."""
    t0 = None
    end = time.monotonic() + WALL_S
    while time.monotonic() < end:
        m = c.recv(["HEARTBEAT", "GLOBAL_POSITION_INT"], 5.0)
        if m is None:
            continue
        if m.get_type() == "GLOBAL_POSITION_INT":
            t0 = t0 if t0 is not None else m.time_boot_ms
            if m.time_boot_ms - t0 > LAND_S * 1000:
                return None
        elif m.get_srcComponent() == 1 and not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED:
            return c.recv("GLOBAL_POSITION_INT", 5.0)
    return None


def _metres_from_home(p, home=None) -> float:
    """Horizontal metres of position ``p`` from ``home`` (a HOME_POSITION; CMAC, the boot
    position, when None)."""
    ref = CMAC if home is None else (home.latitude / 1e7, home.longitude / 1e7, home.altitude / 1e3)
    e, n, _ = pymap3d.geodetic2enu(p.lat / 1e7, p.lon / 1e7, ref[2], *ref[:3])
    return float((e * e + n * n) ** 0.5)


def _story(c: ContractClient) -> str:
    """The modes (custom_mode, armed) the vehicle went through and its last messages."""
    modes = []
    for m in c.seen:
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            k = (m.custom_mode, bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED))
            if not modes or modes[-1] != k:
                modes.append(k)
    return f"modes {modes}, texts {c.texts()[-12:]}"


def _client(url: str, sysid: int) -> ContractClient:
    """A second ground station on SERIAL1 (open once the simulation runs: retried a while)."""
    end = time.monotonic() + 30.0
    while True:
        try:
            return ContractClient(url, sysid, source_system=254)
        except ConnectionRefusedError:
            if time.monotonic() > end:
                raise
            time.sleep(0.5)


def _one_copter_plan(folder):
    """A plan for copter 1 alone from CMAC (where the package's fleet boots): up to 20 m, then
    200 m north at 10 m/s (a hand-made plan, exported as replay files)."""
    import tomllib

    from planner import PlanResult, VehiclePlan, scenario_from_dict

    from gcs.app.export import export
    from gcs.app.planning import save_plan

    folder.mkdir(parents=True, exist_ok=True)
    head = SMALL_TOML.partition("[[vehicle]]")[0]
    lat, lon, _ = pymap3d.enu2geodetic(-500.0, -500.0, 0.0, *CMAC)  # (0.5, 0.5) km of the scenario is CMAC
    text = (head.replace("lat_deg = -35.363261", f"lat_deg = {lat:.9f}").replace("lon_deg = 149.165230", f"lon_deg = {lon:.9f}")
            .replace("takeoff_alt_m = 100.0", "takeoff_alt_m = 20.0").replace("clearance_km = 0.1", "clearance_km = 0.02")
            + '[[vehicle]]\nsysid = 1\nstart_km = [0.5, 0.5, 0.0]\ngoal_km = [0.5, 0.7, 0.02]\ntype = "copter"\n'
              "cruise_speed_m_s = 10.0\nmin_speed_m_s = 2.0\nmax_speed_m_s = 12.0\nmax_bank_deg = 30.0\n"
              "max_climb_m_s = 2.5\nmax_descent_m_s = 1.5\n")
    sc_path = folder / "one_copter.toml"
    sc_path.write_text(text)
    scenario = scenario_from_dict(tomllib.loads(text), source=str(sc_path))
    path = np.array([[0.5, 0.5, 0.0], [0.5, 0.5, 0.02], [0.5, 0.6, 0.02], [0.5, 0.7, 0.02]])
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    vp = VehiclePlan(1, path, length, 0.2, 10.0, length * 1000 / 10.0)
    plan = PlanResult(scenario=scenario.name, algorithm="hand", success=True, message="hand-made", vehicles=(vp,),
                      best_sysid=1, min_separation_km=1.0, min_separation_margin_km=1.0, arrival_spread_s=0.0,
                      history={}, nit=0, seconds=0.0)
    save_plan(plan, folder / "plan.json", scenario)
    export(plan, scenario, folder, ("waypoints",))
    return folder


def _north_m(p) -> float:
    e, n, _ = pymap3d.geodetic2enu(p.lat / 1e7, p.lon / 1e7, CMAC[2], *CMAC)
    return float(n)


def _signal_when_north(c: ContractClient, metres: float, signum: int) -> threading.Thread:
    """A thread sending ``signum`` to this process once the independent station sees the copter
    ``metres`` north of CMAC (the trigger; the checks come after)."""
    def watch():
        if c.recv("GLOBAL_POSITION_INT", WALL_S, lambda p: _north_m(p) > metres) is not None:
            os.kill(os.getpid(), signum)
    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def test_stopped_replays_leave_a_copter_as_told_and_the_next_joins_it(copters, capsys, tmp_path):
    """On a real ArduCopter (sysid 1 of the package's fleet): ``gcs replay --connect`` stopped by
    SIGINT with --on-stop loiter leaves it in LOITER (seen by an independent pymavlink station on
    SERIAL1), the track so far written; the next replay of the same plan joins it (the mission
    downloaded in flight is the plan's: not uploaded, armed or started again, AUTO from its item)
    and, stopped by SIGTERM with --on-stop rtl, leaves it in RTL: it lands at home and disarms."""
    d = _one_copter_plan(tmp_path / "plan")
    url = copters.by_sysid(1).url
    code, out, err = run(capsys, "status", "--connect", url, "--no-tlog", "--timeout", "30")  # SERIAL0: it runs
    assert code == 0, (out, err)
    c = _client(copters.by_sysid(1).serial_url(1), 1)
    try:
        c.stream(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 4)
        t = _signal_when_north(c, 25.0, signal.SIGINT)
        code, out, err = run(capsys, "replay", d, "--connect", url, "--speedup", 10, "--no-limit-check", "--no-tlog",
                             "--on-stop", "loiter", "-q", "--no-pictures", "--out", tmp_path / "r1")
        t.join(5)
        assert code == 130, (out, err)
        assert "flight stopped: Ctrl-C (SIGINT); told each one to LOITER" in out
        assert "UAV 1 (copter): mode LOITER confirmed by HEARTBEAT; mode LOITER, armed, item" in out, out
        assert _mode_seen(c, COPTER["LOITER"])
        assert len((tmp_path / "r1" / "track_uav1.csv").read_text().splitlines()) > 5
        t = _signal_when_north(c, 60.0, signal.SIGTERM)
        code, out, err = run(capsys, "replay", d, "--connect", url, "--speedup", 10, "--no-limit-check",
                             "--tlog", tmp_path / "r2.tlog", "--on-stop", "rtl", "-q", "--no-pictures",
                             "--out", tmp_path / "r2")
        t.join(5)
        assert code == 143, (out, err)
        assert "UAV 1 (copter) is flying this plan's mission (item 3/5): joined, not started again; put back in AUTO " \
               "from there (it was in LOITER)" in out, out
        assert "flight stopped: SIGTERM; told each one to return to launch (RTL)" in out
        assert _mode_seen(c, COPTER["RTL"])
        log = mavutil.mavlink_connection(str(tmp_path / "r2.tlog"))
        sent = []
        while (m := log.recv_match()) is not None:
            if m.get_srcSystem() == 255:
                sent.append(m.command if m.get_type() == "COMMAND_LONG" else m.get_type())
        assert "MISSION_COUNT" not in sent and M.MAV_CMD_COMPONENT_ARM_DISARM not in sent
        p = _landed(c)  # RTL: home, landed, disarmed (the fleet is left on the ground)
        assert p is not None and _metres_from_home(p) < 10.0, p
    finally:
        c.close()


def test_loiter_rtl_and_land_on_three_arducopters(copters, capsys):
    connect = [a for u in copters.urls for a in ("--connect", u)]
    code, out, err = run(capsys, "status", *connect, "--no-tlog", "--timeout", "30")  # SERIAL0: the simulation runs
    assert code == 0, (out, err)
    clients = {s: _client(copters.by_sysid(s).serial_url(1), s) for s in (1, 2, 3)}
    try:
        for s, c in clients.items():
            assert _airborne(c, "copter") is not None, f"copter {s} never got to 20 m"
        # RTL flies to the vehicle's own home (where it armed: its HOME_POSITION, fixed while
        # it flies), not to a fixed point: each one's is asked by its independent station
        homes = {s: _home(c) for s, c in clients.items()}
        assert all(h is not None for h in homes.values()), homes
        for s, c in clients.items():  # on its way north, 300 m: held 60 m out or more
            assert c.recv("GLOBAL_POSITION_INT", WALL_S, lambda p: _metres_from_home(p, homes[s]) > 60.0) is not None
        code, out, err = run(capsys, "loiter", *connect, "--no-tlog")
        assert code == 0, (out, err)
        assert all(_mode_seen(c, COPTER["LOITER"]) for c in clients.values())
        code, out, err = run(capsys, "rtl", *connect, "--sysid", "1,2", "--no-tlog")
        assert code == 0, (out, err)
        assert [ln.split(":")[0] for ln in out.splitlines() if ln.startswith("UAV")] == ["UAV 1 (copter)", "UAV 2 (copter)"]
        code, out, err = run(capsys, "land", *connect, "--sysid", "3", "--no-tlog")
        assert code == 0, (out, err)
        assert "UAV 3 (copter): landing (mode LAND confirmed by HEARTBEAT" in out
        assert _mode_seen(clients[1], COPTER["RTL"]) and _mode_seen(clients[3], COPTER["LAND"])
        where = {s: _landed(c) for s, c in clients.items()}
        assert all(p is not None for p in where.values()), where
        home = {s: _metres_from_home(p, homes[s]) for s, p in where.items()}
        print(f"\nlanded: {', '.join(f'UAV {s} {d:.0f} m from home' for s, d in home.items())}")
        why = {s: f"{home[s]:.0f} m from its home, {_metres_from_home(p):.0f} m from CMAC; {_story(clients[s])}"
               for s, p in where.items()}
        assert home[1] < 10.0 and home[2] < 10.0, why  # RTL: home
        assert home[3] > 50.0, why[3]  # LAND: where it was
    finally:
        for c in clients.values():
            c.close()
