"""MockFleet: several mock vehicles behind UDP sockets on 127.0.0.1, run by one thread.

Topologies:

* router (``port_per_vehicle=False``): one socket for all vehicles, as behind a telemetry
  router: each datagram is parsed once and routed by target_system (0 = broadcast) to the
  vehicles behind it (:mod:`sitl_mock.router`).
* one port per vehicle (``port_per_vehicle=True``): vehicle ``sysid`` listens on
  ``port + sysid`` (as SITL instances at 14540 + sysid), or on an ephemeral port when
  ``port == 0``.

The sockets are servers: a vehicle sends to every address that has sent a datagram to its
socket (the ground station must send first, e.g. its HEARTBEAT, so ``udpout:127.0.0.1:PORT``
works).  Only 127.0.0.1 is bound and only 127.0.0.1 peers are answered.

Each vehicle has two :class:`~sitl_mock.faults.FaultyPipe` s, ``to_gcs`` and ``from_gcs``;
in the router topology each vehicle's ``from_gcs`` faults apply to its own copy of the
datagrams.
"""
from __future__ import annotations

import threading
import time
from contextlib import contextmanager
from collections.abc import Mapping
from dataclasses import asdict

from .clock import VehicleClock
from .endpoint import LOCALHOST, Endpoint
from .faults import DIRECTIONS, FaultSettings, FaultyPipe
from .flight_params import FlightParams
from .items import MISSION, Item, items_from
from .fleet_config import (boot_params, check_sysids, describe_endpoints, personalities,
                           vehicle_homes, vehicle_winds)
from .flight_faults import FlightFault
from .personality import Personality
from .router import Router
from .signing import parse_key
from .track import TrackSample, to_samples
from .vehicle import MockVehicle
from .wind import Wind

class MockFleet:
    """Mock MAVLink vehicles for tests and the ``sitl-mock`` command.

    sysids: system IDs (component 1 each).  personality: ``"ardupilot"``, ``"px4"``, a
    :class:`Personality`, or a mapping sysid -> one of those.  port: router port, or base port
    with ``port_per_vehicle`` (vehicle at port + sysid); 0 = ephemeral.  capacity: items per
    mission type.  signing_key: 32 bytes or 64 hex digits; with a key, unsigned, wrongly signed
    and replayed messages are ignored and counted (:meth:`rejected`) and everything sent is
    signed.  boot_no_space_s: ArduPilot's boot window in simulated seconds after the first
    client message (NO_SPACE until then; None = the personality's, 1.6 s for ArduPilot; 0 = off).
    speedup: simulated seconds per wall second for flight.  seed: seeds all fault RNGs.
    homes: mapping sysid -> (lat_deg, lon_deg, alt_amsl_m).  flight: :class:`FlightParams`
    (None: an ArduPilot vehicle flies within the limits of its parameters, PX4 the defaults).
    vehicle: ArduPilot vehicle type, "plane" or "copter", or a mapping sysid -> type (None:
    the personality's, "plane" for ``"ardupilot"``).
    params: ArduPilot parameter values at boot, {name: value} for all vehicles or a mapping
    sysid -> {name: value} (names and units of :mod:`sitl_mock.params`).  ready_s / home_set_s:
    ArduPilot, simulated seconds after the first client message until arming is allowed (real
    SITL: about 40 s) / home is set.  serial_ports: further UDP ports per vehicle (like SITL's
    SERIAL1, SERIAL2: :meth:`serial_url`); after SETUP_SIGNING they require signed messages,
    while the first port still takes unsigned ones (no faults are applied on them).
    re_request_s / stall_s: override the personality's upload timers (vehicle s: wall s
    outside pauses; tests shorten them).  telemetry_on_request: override whether telemetry waits for REQUEST_DATA_STREAM /
    SET_MESSAGE_INTERVAL (ArduPilot default True, PX4 False).  max_wall_rate_hz: wall-clock
    cap of each telemetry stream.  wind: the air of every vehicle, or a mapping sysid -> one
    (a :class:`~sitl_mock.wind.Wind`, ``"SPEED,FROM_DEG[,TURB[,GUST]]"`` or None for calm; the
    turbulence and gusts seeded by ``seed``); :meth:`set_wind` changes it in flight, and
    :meth:`slow` / :meth:`stall` put faults in flight.

    Use as a context manager (or :meth:`start` / :meth:`stop`).  All methods are thread-safe.
    """

    def __init__(self, sysids=(1, 2, 3), personality="ardupilot", port: int = 0,
                 port_per_vehicle: bool = False, capacity: int = 1000, signing_key=None,
                 boot_no_space_s: float | None = None, speedup: float = 1.0, seed: int = 0,
                 homes: Mapping | None = None, flight: FlightParams | None = None,
                 re_request_s: float | None = None, stall_s: float | None = None,
                 telemetry_on_request: bool | None = None, max_wall_rate_hz: float = 25.0,
                 vehicle=None, params: Mapping | None = None, ready_s: float = 0.0,
                 home_set_s: float = 0.0, serial_ports: int = 0, wind=None):
        self.sysids = check_sysids(sysids)
        if speedup <= 0:
            raise ValueError(f"speedup must be > 0, got {speedup!r}")
        if capacity < 0:
            raise ValueError(f"capacity must be >= 0, got {capacity!r}")
        self.port_per_vehicle = bool(port_per_vehicle)
        self._base_port = int(port)
        self.capacity = int(capacity)
        self.signing_key = parse_key(signing_key)
        self.speedup = float(speedup)
        self.seed = seed
        self.flight = flight
        self.ready_s, self.home_set_s = float(ready_s), float(home_set_s)
        self.max_wall_rate_hz = max_wall_rate_hz
        self._homes = vehicle_homes(self.sysids, homes)
        self.personalities: dict[int, Personality] = personalities(
            self.sysids, personality, vehicle, re_request_s=re_request_s, stall_s=stall_s,
            boot_no_space_s=boot_no_space_s, telemetry_on_request=telemetry_on_request)
        self.params = boot_params(self.sysids, params, self.personalities)
        self._winds: dict[int, Wind] = vehicle_winds(self.sysids, wind)
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._endpoints: dict[int, Endpoint] = {}
        self.serial_ports = int(serial_ports)
        self._serial: dict[tuple[int, int], Endpoint] = {}
        self._router: Router | None = None
        self._clock = VehicleClock()
        self._vehicles: dict[int, MockVehicle] = {}
        self._pipes: dict[tuple[int, str], FaultyPipe] = {}
        self.errors: list[str] = []

    # --- life cycle ----------------------------------------------------------------------
    def start(self) -> "MockFleet":
        """Bind the sockets and start the vehicles' thread; returns self."""
        if self._thread is not None:
            return self
        try:
            self._bind()
        except OSError:
            self._close_sockets()
            raise
        now = self._clock.now()
        for s in self.sysids:
            eps = [self._endpoints[s]] + [self._serial[(s, n)]
                                          for n in range(1, self.serial_ports + 1)]
            to_gcs = FaultyPipe(lambda d, eps=eps: [e.send(d, time.monotonic()) for e in eps],
                                f"{self.seed}/{s}/to_gcs")
            veh = MockVehicle(s, self.personalities[s], self.capacity, self._homes[s],
                              self.speedup, self.signing_key, self.flight,
                              lambda d, p=to_gcs: p.offer(d, time.monotonic()), now,
                              self.max_wall_rate_hz, params=self.params[s] or None,
                              ready_s=self.ready_s, home_set_s=self.home_set_s,
                              wind=self._winds[s], seed=self.seed)
            from_gcs = FaultyPipe(lambda msgs, v=veh: v.accept(msgs, self._clock.now()),
                                  f"{self.seed}/{s}/from_gcs")
            self._vehicles[s] = veh
            self._pipes[(s, "to_gcs")] = to_gcs
            self._pipes[(s, "from_gcs")] = from_gcs
        self._router = Router(self._vehicles, {s: self._pipes[(s, "from_gcs")] for s in self.sysids},
                              {s: self._pipes[(s, "to_gcs")] for s in self.sysids},
                              self._all_endpoints(), self._clock)
        self._stop.clear()
        self._thread = threading.Thread(target=self._router.serve, name="sitl_mock", daemon=True,
                                        args=(self._stop, self._lock, self.errors))
        self._thread.start()
        return self

    def _bind(self) -> None:
        if self.port_per_vehicle:
            for s in self.sysids:
                self._endpoints[s] = Endpoint(self._base_port + s if self._base_port else 0, [s])
        else:
            ep = Endpoint(self._base_port, self.sysids)
            for s in self.sysids:
                self._endpoints[s] = ep
        for s in self.sysids:
            for n in range(1, self.serial_ports + 1):
                self._serial[(s, n)] = Endpoint(0, [s], port_index=n)

    def stop(self) -> None:
        """Stop the thread and close the sockets (idempotent)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None
        self._close_sockets()

    def _all_endpoints(self):
        eps = list(self._endpoints.values()) + list(self._serial.values())
        return list({id(e): e for e in eps}.values())

    def _close_sockets(self) -> None:
        for ep in self._all_endpoints():
            ep.close()

    def __enter__(self) -> "MockFleet":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
        if self.errors and exc[0] is None:
            raise RuntimeError("sitl_mock thread failed:\n" + "\n".join(self.errors))

    # --- pausing -------------------------------------------------------------------------
    def pause(self) -> None:
        """Freeze the vehicles' time: from now until :meth:`resume` no vehicle moves, and
        ``time_boot_ms``, the telemetry streams and every timer of theirs (upload re-request /
        stall, boot window, ready_s, home_set_s, a reboot's downtime) stand still, while the
        sockets are still served: messages are answered (with the frozen state), commands and
        uploads taken, HEARTBEATs sent at 1 Hz of wall time, so a link stays up.  For a ground
        station in the same process that computes (a re-plan) without its wall time becoming
        vehicle time.  Pauses nest (each needs its resume); thread-safe."""
        with self._lock:
            if not self._clock.paused and self._router is not None:
                self._router.tick(self._clock.wall())  # every vehicle up to the pause instant
            self._clock.pause()

    def resume(self) -> None:
        """Undo one :meth:`pause`; after the last the vehicles go on exactly where they stood
        (their flight continues as if the pause had not been)."""
        with self._lock:
            self._clock.resume()

    @contextmanager
    def paused(self):
        """``with fleet.paused(): ...``: :meth:`pause` for the block, :meth:`resume` after it."""
        self.pause()
        try:
            yield self
        finally:
            self.resume()

    @property
    def is_paused(self) -> bool:
        """True between :meth:`pause` and its :meth:`resume`."""
        return self._clock.paused

    # --- API -----------------------------------------------------------------------------
    def _vehicle(self, sysid: int) -> MockVehicle:
        try:
            return self._vehicles[sysid]
        except KeyError:
            raise KeyError(f"no mock vehicle with sysid {sysid} (have {self.sysids}); "
                           "is the fleet started?") from None

    @property
    def ports(self) -> dict[int, int]:
        """{sysid: bound UDP port} (the same port for all in the router topology)."""
        return {s: self._endpoints[s].port for s in self.sysids}

    def serial_url(self, sysid: int, n: int = 1) -> str:
        """``udpout:`` string of vehicle ``sysid``'s further port ``n`` (1..serial_ports)."""
        try:
            return f"udpout:{LOCALHOST}:{self._serial[(sysid, n)].port}"
        except KeyError:
            raise KeyError(f"vehicle {sysid} has no serial port {n} (serial_ports="
                           f"{self.serial_ports})") from None

    @property
    def urls(self) -> dict[int, str]:
        """{sysid: "udpout:127.0.0.1:PORT"}: the pymavlink connection string of each vehicle."""
        return {s: f"udpout:{LOCALHOST}:{p}" for s, p in self.ports.items()}

    def mission(self, sysid: int, mission_type: int = MISSION,
                as_reported: bool = False) -> list[Item]:
        """The stored items (:class:`~sitl_mock.mission.Item`, MISSION_ITEM_INT fields) of one
        mission type, as received; ``as_reported`` gives them as a download reports them
        (ArduPilot: item 0 = home, the rest in the form ArduPilot stores, frames without _INT)."""
        with self._lock:
            ms = self._vehicle(sysid).mission
            return ms.reported(mission_type) if as_reported else list(ms.store[mission_type])

    def set_mission(self, sysid: int, items, mission_type: int = MISSION) -> None:
        """Put items straight into storage (objects or dicts with MISSION_ITEM_INT fields)."""
        conv = items_from(items, mission_type)
        with self._lock:
            self._vehicle(sysid).mission.store[mission_type] = conv

    def opaque_id(self, sysid: int, mission_type: int = MISSION) -> int:
        """The opaque_id the vehicle reports for a mission type (0 = not supported)."""
        with self._lock:
            return self._vehicle(sysid).mission.opaque_id(mission_type)

    def set_faults(self, sysid: int | None = None, direction: str = "both", **settings) -> None:
        """Change faults while running; ``sysid`` None = every vehicle.

        direction: ``"both"``, ``"to_gcs"`` or ``"from_gcs"``.  settings: any of
        loss, duplicate, reorder (probabilities), latency_ms, jitter_ms, reorder_hold_ms (ms),
        silent (bool); fields not given keep their value.
        """
        dirs = DIRECTIONS if direction == "both" else (direction,)
        if any(d not in DIRECTIONS for d in dirs):
            raise ValueError(f"direction must be 'both', 'to_gcs' or 'from_gcs', got {direction!r}")
        with self._lock:
            for s in (self.sysids if sysid is None else (sysid,)):
                self._vehicle(s)
                for d in dirs:
                    pipe = self._pipes[(s, d)]
                    pipe.settings = pipe.settings.updated(**settings)

    def clear_faults(self, sysid: int | None = None) -> None:
        """Back to a perfect link (queued datagrams are still delivered)."""
        with self._lock:
            for s in (self.sysids if sysid is None else (sysid,)):
                for d in DIRECTIONS:
                    self._pipes[(s, d)].settings = FaultSettings()

    def faults(self, sysid: int) -> dict[str, FaultSettings]:
        """{direction: FaultSettings} of one vehicle."""
        with self._lock:
            return {d: self._pipes[(sysid, d)].settings for d in DIRECTIONS}

    def reboot(self, sysid: int, downtime_s: float = 0.0) -> None:
        """Reboot one vehicle now: transfers, arming, flight, streams and in-flight datagrams
        are lost, stored missions kept; silent and deaf for ``downtime_s`` seconds (of the
        vehicle clock: a pause stops them too)."""
        with self._lock:
            now = self._clock.now()
            self._vehicle(sysid).reboot(now, downtime_s)
            for d in DIRECTIONS:
                self._pipes[(sysid, d)].clear()

    def rejected(self, sysid: int) -> dict[str, int]:
        """Messages addressed to ``sysid`` that signing rejected:
        {'unsigned': n, 'bad_signature': n, 'replay': n} (all 0 without a key)."""
        with self._lock:
            g = self._vehicle(sysid).guard
            return dict(g.counts) if g else {"unsigned": 0, "bad_signature": 0, "replay": 0}

    def stats(self, sysid: int) -> dict:
        """Counters: mission transfers, pipe datagrams per direction, messages handled."""
        with self._lock:
            v = self._vehicle(sysid)
            return {"mission": asdict(v.mission.stats),
                    "to_gcs": asdict(self._pipes[(sysid, "to_gcs")].stats),
                    "from_gcs": asdict(self._pipes[(sysid, "from_gcs")].stats),
                    "received": v.link.received,
                    "ignored_other_target": v.link.ignored_other_target}

    def state(self, sysid: int) -> dict:
        """A snapshot: armed, mode, current seq, lat/lon (deg), alt_amsl_m, rel_alt_m,
        speed_m_s (over the ground; also as speed_mps, its old name), airspeed_m_s (as VFR_HUD
        reports it), heading_deg, time_boot_ms, airborne, mission_complete, uploading, home,
        down, wind (:class:`~sitl_mock.wind.Wind`), speed_cap_m_s (a slow fault's, or None),
        held_s (a stall fault's seconds to go)."""
        with self._lock:
            return self._vehicle(sysid).snapshot()

    # --- weather and faults in flight ----------------------------------------------------
    def set_wind(self, wind, sysid: int | None = None) -> None:
        """Change the wind now, for vehicle ``sysid`` or (None) every vehicle: a
        :class:`~sitl_mock.wind.Wind`, ``"SPEED,FROM_DEG[,TURB[,GUST]]"`` or None (calm).  The
        vehicles fly on in it; their turbulence and gusts carry on from the same seed."""
        w = Wind.of(wind)
        with self._lock:
            for s in (self.sysids if sysid is None else (sysid,)):
                self._vehicle(s).air.set(w)
                self._winds[s] = w

    def wind(self, sysid: int) -> Wind:
        """The wind vehicle ``sysid`` flies in."""
        return self._winds[self._vehicle(sysid).sysid]

    def slow(self, sysid: int, max_speed_m_s: float | None, for_s: float | None = None,
             after_arm_s: float | None = None) -> None:
        """Slow vehicle ``sysid``: its top speed ``max_speed_m_s`` (a plane's airspeed, not below
        AIRSPEED_MIN; a copter's speed) for ``for_s`` simulated seconds (None: until
        ``slow(sysid, None)`` lifts it), now or ``after_arm_s`` simulated seconds after it arms.
        Mode, current item and reports stay as they were: only its motion shows it."""
        with self._lock:
            faults = self._vehicle(sysid).flight_faults
            if max_speed_m_s is None:
                faults.lift_slow()
            else:
                faults.add(FlightFault("slow", for_s, max_speed_m_s, after_arm_s))

    def stall(self, sysid: int, for_s: float, after_arm_s: float | None = None) -> None:
        """Hold vehicle ``sysid`` where it is (a plane circles, a copter hovers) for ``for_s``
        simulated seconds, now (it must be in the air) or ``after_arm_s`` simulated seconds
        after it arms (once it is in the air); then it flies on with its mission."""
        with self._lock:
            self._vehicle(sysid).flight_faults.add(FlightFault("stall", for_s, None, after_arm_s))

    def set_home(self, sysid: int, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        """Move a vehicle's home (and, on the ground, the vehicle) to the given position."""
        with self._lock:
            self._homes[sysid] = (lat_deg, lon_deg, alt_amsl_m)
            self._vehicle(sysid).set_home((lat_deg, lon_deg, alt_amsl_m))

    def track(self, sysid: int) -> list[TrackSample]:
        """The flown track since boot, one sample per simulated flight step while moving
        (plus one at boot / home change): see :class:`~sitl_mock.track.TrackSample`."""
        with self._lock:
            raw = list(self._vehicle(sysid).track.samples)
        return to_samples(raw)

    def sim_time_s(self, sysid: int) -> float:
        """Simulated seconds since the vehicle booted."""
        with self._lock:
            return self._vehicle(sysid).sim_s

    def vehicle(self, sysid: int) -> MockVehicle:
        """The :class:`MockVehicle` itself (hold no reference across threads without care)."""
        return self._vehicle(sysid)

    def describe(self) -> str:
        """One line per listening socket: where a ground station connects."""
        return describe_endpoints([self._endpoints[s] for s in self.sysids], self.personalities)
