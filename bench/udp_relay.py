"""A seeded lossy UDP relay between one ground-station port and MAVLink vehicles (bench only).

The ground station sends to :attr:`UdpRelay.port` (``udpout:127.0.0.1:PORT``); the relay
forwards each datagram to the vehicles and their replies back, dropping each datagram with
probability ``loss_up`` (towards the vehicles) or ``loss_down`` (towards the ground station),
from one ``random.Random(seed)``.  With ``route=True`` it is a router like mavlink-router:
a datagram addressed to a system (MAVLink ``target_system``, read with pymavlink) goes only to
that vehicle's port, a broadcast (no target, or 0) to all; otherwise every datagram goes to
every vehicle.  Binds 127.0.0.1 only, ephemeral ports; the thread stops within 50 ms of
:meth:`close`.
"""
from __future__ import annotations

import random
import select
import socket
import threading

from gcs.dialect import MAV

LOCALHOST = "127.0.0.1"


class UdpRelay:
    """``vehicles``: {sysid: UDP port the vehicle listens on}.  Counts in :attr:`counts`."""

    def __init__(self, vehicles: dict[int, int], *, loss_up: float = 0.0,
                 loss_down: float = 0.0, seed: int = 0, route: bool = False):
        if not (0.0 <= loss_up <= 1.0 and 0.0 <= loss_down <= 1.0):
            raise ValueError(f"loss must be in 0..1, got {loss_up}, {loss_down}")
        self.vehicles = {int(s): (LOCALHOST, int(p)) for s, p in vehicles.items()}
        self.loss_up, self.loss_down, self.route = loss_up, loss_down, route
        self.rng = random.Random(seed)
        self.front = self._socket()
        self.back = self._socket()
        self.port = self.front.getsockname()[1]
        self.gcs_addr = None
        self.counts = {"up": 0, "down": 0, "dropped": 0}
        self._parser = MAV.MAVLink(None)
        self._parser.robust_parsing = True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="udp-relay", daemon=True)

    @staticmethod
    def _socket():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((LOCALHOST, 0))
        return s

    @property
    def url(self) -> str:
        return f"udpout:{LOCALHOST}:{self.port}"

    def _keep(self, p: float) -> bool:
        if p > 0 and self.rng.random() < p:
            self.counts["dropped"] += 1
            return False
        return True

    def _targets(self, data: bytes):
        if not self.route:
            return self.vehicles.values()
        try:
            msgs = self._parser.parse_buffer(data) or []
        except MAV.MAVError:
            msgs = []
        ts = getattr(msgs[0], "target_system", 0) if msgs else 0
        if ts and ts in self.vehicles:
            return [self.vehicles[ts]]
        return self.vehicles.values()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                if s is self.front:
                    self.gcs_addr = addr
                    self.counts["up"] += 1
                    if self._keep(self.loss_up):
                        for a in self._targets(data):
                            self.back.sendto(data, a)
                elif self.gcs_addr is not None:
                    self.counts["down"] += 1
                    if self._keep(self.loss_down):
                        self.front.sendto(data, self.gcs_addr)

    def __enter__(self):
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        self.front.close()
        self.back.close()

    def __exit__(self, *exc):
        self.close()
