"""MAVSDK on both sides for the upload benchmark: an autopilot (``MissionRawServer``) and the
ground station's ``mission_raw`` uploader.  127.0.0.1 only; every wait is bounded."""
from __future__ import annotations

import threading
import time

from gcs.link.compare import compare_items
from gcs.mission.items import MissionItem


class MavsdkVehicle:
    """One MAVSDK autopilot (MissionRawServer) with system ``sysid`` listening on a UDP port;
    ``received``: the items of the last mission it accepted (MissionItem)."""

    def __init__(self, sysid: int):
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer, MissionRawServerResult

        self.port = _free_udp_port()
        cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        cfg.system_id = sysid
        self.mavsdk = Mavsdk(cfg)
        self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        self.server = MissionRawServer(self.mavsdk.server_component())
        self.received = None
        ok = MissionRawServerResult.SUCCESS

        def on_mission(result, plan, _ud):
            if result == ok:
                self.received = [MissionItem(
                    int(i.seq), int(i.frame), int(i.command), int(i.current),
                    int(i.autocontinue), float(i.param1), float(i.param2), float(i.param3),
                    float(i.param4), int(i.x), int(i.y), float(i.z), int(i.mission_type))
                    for i in plan.mission_items]
        self._cb = on_mission
        self.server.subscribe_incoming_mission(on_mission)

    def close(self):
        self.mavsdk.destroy()


def _free_udp_port() -> int:
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sk:
        sk.bind(("127.0.0.1", 0))
        return sk.getsockname()[1]


def held_by(v, mission, timeout_s=2.0) -> bool:
    """Whether MAVSDK vehicle ``v`` holds exactly ``mission`` (its callback may lag a little)."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if v.received is not None and compare_items(mission.items, v.received) == []:
            return True
        time.sleep(0.01)
    return False


def mavsdk_upload(relays, missions, timeout_s):
    """MAVSDK's ground station uploads ``missions`` through ``relays``; {sysid: success}."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionItem as MItem, MissionRaw, MissionRawResult

    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        for r in relays.values():
            m.add_any_connection(f"udpout://127.0.0.1:{r.port}")
        deadline = time.monotonic() + timeout_s
        systems = {}
        while time.monotonic() < deadline and len(systems) < len(relays):
            for sys_ in m.get_systems():
                sid = sys_.get_system_id()
                if sid in relays and sid not in systems and sys_.has_autopilot():
                    systems[sid] = sys_
            time.sleep(0.01)
        results, done, lock = {}, threading.Event(), threading.Lock()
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
        return {s: results.get(s) == MissionRawResult.SUCCESS for s in relays}
    finally:
        m.destroy()
