"""A lossy MAVLink relay for TCP: put it between a ground station and a real (SITL) vehicle.

``LossyRelay(("127.0.0.1", 5760), loss_up=0.2, loss_down=0.2, seed=1)`` listens on an ephemeral
127.0.0.1 TCP port (``.url`` is ``tcp:127.0.0.1:<port>``).  For each client that connects it
opens its own connection to the upstream port, cuts both byte streams into whole MAVLink frames
with pymavlink's parser (``msg.get_msgbuf()``: the frame exactly as it came, signature included)
and drops each frame with probability ``loss_up`` (client -> vehicle) or ``loss_down``
(vehicle -> client), from a ``random.Random`` seeded per direction.  Bytes that are no frame
(bad prefix, bad CRC) pass unchanged: the relay loses frames, it does not corrupt them.

Bounded: one thread, waits of at most ``poll_s`` seconds, at most ``max_pending`` bytes buffered
per direction (a client that does not read loses what does not fit, counted as dropped);
``stop()`` (or leaving the ``with`` block) closes every socket and joins the thread.
"""
from __future__ import annotations

import random
import select
import socket
import threading
from dataclasses import dataclass, field

from ._mav import mavlink2

__all__ = ["LossyRelay", "FrameCutter", "RelayStats"]


class FrameCutter:
    """Cuts a byte stream into MAVLink frames (pymavlink's parser, no signature check).

    ``feed(data)`` returns ``[(is_frame, raw bytes), ...]`` in stream order."""

    def __init__(self):
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True

    def feed(self, data: bytes) -> list[tuple[bool, bytes]]:
        out = []
        for msg in self.parser.parse_buffer(data) or []:
            raw = bytes(msg.get_msgbuf())
            out.append((msg.get_type() != "BAD_DATA", raw))
        return out


@dataclass
class RelayStats:
    """Frames forwarded / dropped per direction ("up": client -> vehicle, "down": back)."""

    forwarded: dict = field(default_factory=lambda: {"up": 0, "down": 0})
    dropped: dict = field(default_factory=lambda: {"up": 0, "down": 0})
    clients: int = 0


class _Pipe:
    """One direction of one client session."""

    def __init__(self, name: str, loss: float, rng: random.Random, max_pending: int):
        self.name, self.loss, self.rng, self.max_pending = name, loss, rng, max_pending
        self.cutter = FrameCutter()
        self.pending = bytearray()

    def take(self, data: bytes, stats: RelayStats) -> None:
        for is_frame, raw in self.cutter.feed(data):
            if is_frame and self.rng.random() < self.loss:
                stats.dropped[self.name] += 1
                continue
            if len(self.pending) + len(raw) > self.max_pending:
                stats.dropped[self.name] += 1
                continue
            self.pending += raw
            if is_frame:
                stats.forwarded[self.name] += 1


class LossyRelay:
    """Relay between a client on ``.url`` and ``upstream`` (``(host, port)`` or ``"tcp:host:port"``),
    dropping MAVLink frames at random (seeded).  A context manager; see the module docstring."""

    def __init__(self, upstream, *, loss_up: float = 0.0, loss_down: float = 0.0, seed: int = 0,
                 max_pending: int = 1 << 20, poll_s: float = 0.05, connect_timeout_s: float = 5.0):
        if isinstance(upstream, str):
            host, port = upstream.split(":")[-2:]
            upstream = (host, int(port))
        for name, p in (("loss_up", loss_up), ("loss_down", loss_down)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be within 0..1, got {p}")
        self.upstream = (str(upstream[0]), int(upstream[1]))
        self.loss_up, self.loss_down, self.seed = float(loss_up), float(loss_down), int(seed)
        self.max_pending, self.poll_s = int(max_pending), float(poll_s)
        self.connect_timeout_s = float(connect_timeout_s)
        self.stats = RelayStats()
        self._listener: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._session = 0
        self.error: str | None = None  # why the last upstream connection failed, if it did

    @property
    def port(self) -> int:
        assert self._listener is not None, "relay not started"
        return self._listener.getsockname()[1]

    @property
    def url(self) -> str:
        """The pymavlink connection string of the relay's client side."""
        return f"tcp:127.0.0.1:{self.port}"

    def start(self) -> "LossyRelay":
        ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        ls.bind(("127.0.0.1", 0))
        ls.listen(4)
        ls.setblocking(False)
        self._listener = ls
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="lossy-relay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self._listener is not None:
            self._listener.close()
            self._listener = None

    def __enter__(self) -> "LossyRelay":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- the thread ---------------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            r, _, _ = select.select([self._listener], [], [], self.poll_s)
            if not r:
                continue
            try:
                client, _ = self._listener.accept()
            except OSError:
                continue
            self._serve(client)

    def _serve(self, client: socket.socket) -> None:
        """Relay one client until either side closes or the relay stops (one at a time)."""
        self.stats.clients += 1
        self._session += 1
        try:
            up = socket.create_connection(self.upstream, timeout=self.connect_timeout_s)
        except OSError as e:
            self.error = f"cannot connect to {self.upstream[0]}:{self.upstream[1]}: {e}"
            client.close()
            return
        base = self.seed * 1_000_003 + self._session * 2
        pipes = {client: (_Pipe("up", self.loss_up, random.Random(base), self.max_pending), up),
                 up: (_Pipe("down", self.loss_down, random.Random(base + 1), self.max_pending),
                      client)}
        for s in (client, up):
            s.setblocking(False)
        try:
            self._pump(pipes)
        finally:
            client.close()
            up.close()

    def _pump(self, pipes) -> None:
        socks = list(pipes)
        while not self._stop.is_set():
            writers = [dst for src, (pipe, dst) in pipes.items() if pipe.pending]
            r, w, _ = select.select(socks, writers, [], self.poll_s)
            for src in r:
                try:
                    data = src.recv(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    return
                if not data:
                    self._flush(pipes)  # a side closed: deliver what is due, end the session
                    return
                pipes[src][0].take(data, self.stats)
            for src, (pipe, dst) in pipes.items():
                if pipe.pending and dst in w:
                    try:
                        n = dst.send(pipe.pending)
                    except (BlockingIOError, InterruptedError):
                        continue
                    except OSError:
                        return
                    del pipe.pending[:n]

    @staticmethod
    def _flush(pipes, timeout_s: float = 1.0) -> None:
        for pipe, dst in pipes.values():
            if pipe.pending:
                try:
                    dst.settimeout(timeout_s)
                    dst.sendall(pipe.pending)
                except OSError:
                    pass
                pipe.pending.clear()
