"""One bound UDP socket of the mock on 127.0.0.1 and the ground stations it has heard from.

The sockets are servers: what a vehicle sends goes to every 127.0.0.1 address that has sent a
datagram to its socket in the last ``PEER_TIMEOUT_S`` (at most ``MAX_PEERS`` of them, the
oldest forgotten first), so a ground station connects with ``udpout:127.0.0.1:PORT`` and must
send first.
"""
from __future__ import annotations

import socket

LOCALHOST = "127.0.0.1"
PEER_TIMEOUT_S = 120.0
MAX_PEERS = 16


#: The receive buffer asked for each port (bytes; Linux caps it at net.core.rmem_max).
RECEIVE_BUFFER_BYTES = 1 << 20

class Endpoint:
    """A non-blocking UDP socket bound to 127.0.0.1:``port`` (0: ephemeral).

    ``vehicles``: the sysids behind it (all of them in the router topology); ``port_index`` 0
    for a vehicle's first port, n for its SERIALn-like further port.
    """

    def __init__(self, port: int, vehicles=(), port_index: int = 0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            # a ground station's burst to 50 vehicles behind one port (about 300 datagrams) is
            # kept while the serving thread waits for the CPU (Linux's default held about 200)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
            self.sock.bind((LOCALHOST, port))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.peers: dict[tuple[str, int], float] = {}
        self.vehicles: list[int] = list(vehicles)
        self.port_index = port_index

    def note_peer(self, addr, now: float) -> None:
        """``addr`` sent us a datagram at wall time ``now``."""
        self.peers[addr] = now
        if len(self.peers) > MAX_PEERS:
            oldest = min(self.peers, key=self.peers.get)
            del self.peers[oldest]

    def send(self, data: bytes, now: float) -> None:
        """One datagram to every peer heard from within PEER_TIMEOUT_S of ``now``."""
        for addr, seen in list(self.peers.items()):
            if now - seen > PEER_TIMEOUT_S:
                del self.peers[addr]
                continue
            try:
                self.sock.sendto(data, addr)
            except OSError:
                pass

    def datagrams(self, now: float):
        """Yield each datagram waiting on the socket from a 127.0.0.1 peer (noting the peer)."""
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except OSError:  # BlockingIOError: nothing more; others: the socket is gone
                return
            if addr[0] != LOCALHOST:
                continue
            self.note_peer(addr, now)
            yield data

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass
