"""Helpers for the uploader's integration tests: MAVSDK vehicles and a lossy UDP proxy.

Everything binds 127.0.0.1 on ephemeral ports; every wait is bounded.
"""
from __future__ import annotations

import random
import select
import socket
import threading
import time
from contextlib import contextmanager

from gcs.mission.items import MissionItem


def free_udp_port() -> int:
    """An ephemeral UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond, timeout_s: float, step_s: float = 0.01) -> bool:
    """Poll ``cond()`` until true or ``timeout_s`` seconds pass."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(step_s)
    return bool(cond())


class MavsdkVehicle:
    """One MAVSDK autopilot (MissionRawServer) with system ID ``sysid`` on ``udpin`` ``port``.

    ``received`` holds the items of the last mission MAVSDK accepted (as MissionItem).
    """

    def __init__(self, sysid: int, port: int | None = None):
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer, MissionRawServerResult

        self.sysid = sysid
        self.port = port or free_udp_port()
        cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        cfg.system_id = sysid
        self.mavsdk = Mavsdk(cfg)
        res = self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        if int(res) != 0:
            raise RuntimeError(f"MAVSDK could not listen on {self.port}: {res}")
        self.server = MissionRawServer(self.mavsdk.server_component())
        self.received: list[MissionItem] | None = None
        self.results = []
        self._ok = MissionRawServerResult.SUCCESS

        def on_mission(result, plan, _ud):
            self.results.append(result)
            if result == self._ok:
                self.received = [MissionItem(
                    int(i.seq), int(i.frame), int(i.command), int(i.current),
                    int(i.autocontinue), float(i.param1), float(i.param2), float(i.param3),
                    float(i.param4), int(i.x), int(i.y), float(i.z), int(i.mission_type))
                    for i in plan.mission_items]
        self._cb = on_mission
        self.server.subscribe_incoming_mission(on_mission)

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def close(self):
        self.mavsdk.destroy()


@contextmanager
def mavsdk_vehicles(sysids=(1, 2, 3)):
    vs = {}
    try:
        for s in sysids:
            vs[s] = MavsdkVehicle(s)
        yield vs
    finally:
        for v in vs.values():
            v.close()


class LossyProxy:
    """A UDP relay on 127.0.0.1: the GCS sends to ``port``; packets go to every upstream
    address (a dumb router: vehicles pick theirs by target_system) and replies come back.

    ``loss_up`` / ``loss_down``: drop probability towards the vehicles / towards the GCS,
    seeded by ``seed``.  ``drop_all`` makes the link dead (vehicle gone).
    """

    def __init__(self, upstream_ports, loss_up=0.0, loss_down=0.0, seed=0):
        self.up = [("127.0.0.1", p) for p in upstream_ports]
        self.loss_up, self.loss_down = loss_up, loss_down
        self.rng = random.Random(seed)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.gcs_addr = None
        self.drop_all = False
        self.counts = {"up": 0, "down": 0, "dropped": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def _keep(self, p):
        if self.drop_all or self.rng.random() < p:
            self.counts["dropped"] += 1
            return False
        return True

    def _run(self):
        while not self._stop.is_set():
            r, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for s in r:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                if s is self.front:
                    self.gcs_addr = addr
                    self.counts["up"] += 1
                    if self._keep(self.loss_up):
                        for a in self.up:
                            self.back.sendto(data, a)
                elif self.gcs_addr is not None:
                    self.counts["down"] += 1
                    if self._keep(self.loss_down):
                        self.front.sendto(data, self.gcs_addr)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2)
        self.front.close()
        self.back.close()
