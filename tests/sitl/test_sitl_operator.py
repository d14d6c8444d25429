"""The operator's commands on three real ArduCopter SITL (the package's shared fleet): airborne
(started by an independent pymavlink ground station on each vehicle's SERIAL1), ``gcs loiter``
holds all three, ``gcs rtl`` brings two home and ``gcs land`` lands the third where it is (60 m or more out), each
confirmed by the vehicle; the independent station sees the modes, then each one landed and
disarmed (the two at home).  The fleet is left on the ground, disarmed.  Every wait is bounded
by the vehicles' own time (and a wall bound for a starved machine)."""
from __future__ import annotations

import time

import pymap3d

from tests.sitl.test_contract_home_rtl import WALL_S, _airborne, _home
from tests.support.cli_helpers import run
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
