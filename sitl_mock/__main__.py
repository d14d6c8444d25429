"""``sitl-mock`` / ``python -m sitl_mock``: run mock vehicles until Ctrl-C.

Only parses arguments and runs a :class:`~sitl_mock.MockFleet`; prints where it listens.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys
import threading

from .fleet import MockFleet
from .flight_faults import FlightFault
from .wind import Wind


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _sysids(text: str) -> tuple[int, ...]:
    try:
        ids = tuple(int(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sysids wants comma-separated integers, got {text!r}")
    if not ids or any(not 1 <= i <= 254 for i in ids) or len(set(ids)) != len(ids):
        raise argparse.ArgumentTypeError(f"--sysids wants distinct IDs in 1..254, got {text!r}")
    return ids


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"a UDP port in 0..65535 is needed, got {text}")
    return v


def _prob(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"a probability in [0, 1] is needed, got {text}")
    return v


def _finite(lo: float, hi: float, *, lo_open: bool = False):
    """An argparse type: a finite number in [lo, hi] (``lo_open``: lo excluded); NaN / inf refused
    here, before any vehicle starts (``--speedup nan`` used to run with a clock that never moved)."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi):
            raise argparse.ArgumentTypeError(f"must be a finite number {'>' if lo_open else '>='} {lo:g} "
                                             f"and <= {hi:g}, got {text}")
        return v
    return parse


def _vehicles(text: str):
    """``plane``, ``copter`` or per vehicle ``1=copter,2=plane``."""
    if "=" not in text:
        if text not in ("plane", "copter"):
            raise argparse.ArgumentTypeError(f"--vehicle wants plane or copter (or 1=copter,...), got {text!r}")
        return text
    out = {}
    for part in text.split(","):
        sid, _, kind = part.partition("=")
        if not sid.strip().isdigit() or kind not in ("plane", "copter"):
            raise argparse.ArgumentTypeError(f"--vehicle wants SYSID=plane|copter pairs, got {part!r}")
        out[int(sid)] = kind
    return out


def _home(text: str) -> tuple[int, tuple[float, float, float], float]:
    """``SYSID=LAT,LON,ALT[,HDG]`` (deg, deg, m AMSL, deg from north) -> (sysid, (lat, lon, alt),
    heading): the values of ArduPilot SITL's ``--home`` (a plane takes off along the heading)."""
    sid, _, rest = text.partition("=")
    try:
        v = [float(x) for x in rest.split(",")]
        ok = sid.strip().isdigit() and len(v) in (3, 4) and all(math.isfinite(x) for x in v) \
            and -90 <= v[0] <= 90 and -180 <= v[1] <= 180
    except ValueError:
        ok = False
    if not ok:
        raise argparse.ArgumentTypeError(f"--home wants SYSID=LAT,LON,ALT[,HDG] (deg in range, m), got {text!r}")
    return int(sid), (v[0], v[1], v[2]), (v[3] if len(v) == 4 else 0.0)


def _param(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param wants NAME=VALUE, got {text!r}") from None


def _for_vehicle(text: str, what: str) -> tuple[int | None, list[float]]:
    """``[SYSID=]X,Y,...`` -> (sysid or None, the numbers)."""
    sid, eq, rest = text.partition("=") if "=" in text else ("", "", text)
    try:
        if eq and not sid.strip().isdigit():
            raise ValueError
        return (int(sid) if eq else None), [float(x) for x in rest.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"wants {what}, got {text!r}") from None


def _wind(text: str) -> tuple[int | None, Wind]:
    """``[SYSID=]SPEED,FROM_DEG[,TURB[,GUST]]``: the wind of every vehicle, or of one."""
    what = "[SYSID=]SPEED,FROM_DEG[,TURB[,GUST]] (m/s, deg it blows from, m/s, m/s)"
    sid, v = _for_vehicle(text, what)
    if not 2 <= len(v) <= 4:
        raise argparse.ArgumentTypeError(f"wants {what}, got {text!r}")
    try:
        return sid, Wind(*v)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (in {text!r})") from None


def _fault(kind: str, what: str, n_speed: int):
    """An argparse type: ``SYSID=[MAX_M_S,]FOR_S[,AFTER_ARM_S]`` -> (sysid, FlightFault)."""
    def parse(text: str) -> tuple[int, FlightFault]:
        sid, v = _for_vehicle(text, what)
        if sid is None or not n_speed + 1 <= len(v) <= n_speed + 2:
            raise argparse.ArgumentTypeError(f"wants {what}, got {text!r}")
        after = v[n_speed + 1] if len(v) == n_speed + 2 else 0.0
        try:
            return sid, FlightFault(kind, v[n_speed], v[0] if n_speed else None, after)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{exc} (in {text!r})") from None
    return parse


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="sitl-mock",
        description="Mock MAVLink 2 vehicles on 127.0.0.1. A ground station connects with "
                    "udpout:127.0.0.1:PORT and must send first (e.g. its HEARTBEAT).")
    ap.add_argument("--sysids", type=_sysids, default=(1, 2, 3),
                    help="comma-separated system IDs (default 1,2,3)")
    ap.add_argument("--port", type=_port, default=None,
                    help="UDP port (router topology, default 14550) or base port with "
                         "--port-per-vehicle (vehicle at base + sysid, default 14540); 0 = ephemeral")
    ap.add_argument("--port-per-vehicle", action="store_true",
                    help="one UDP port per vehicle instead of one shared router port")
    ap.add_argument("--personality", choices=("ardupilot", "px4"), default="ardupilot")
    ap.add_argument("--vehicle", type=_vehicles, default="plane",
                    help="ArduPilot vehicle type: plane (default) or copter, or per vehicle "
                         "1=copter,2=plane")
    ap.add_argument("--home", type=_home, action="append", default=[], metavar="SYSID=LAT,LON,ALT[,HDG]",
                    help="a vehicle's boot position, as SITL's --home (gcs replay names it when a home is "
                         "wrong); repeatable; default a test site near Zurich")
    ap.add_argument("--param", type=_param, action="append", default=[],
                    help="ArduPilot parameter at boot, NAME=VALUE in ArduPilot's units "
                         "(e.g. ANGLE_MAX=4500); repeatable")
    ap.add_argument("--ready-s", type=_finite(0.0, 1e6), default=0.0,
                    help="ArduPilot: simulated s after the first client until arming is "
                         "allowed (real SITL: about 40; default 0)")
    ap.add_argument("--loss", type=_prob, default=0.0, help="packet loss per direction (0..1)")
    ap.add_argument("--duplicate", type=_prob, default=0.0, help="duplication per direction")
    ap.add_argument("--reorder", type=_prob, default=0.0, help="reordering per direction")
    ap.add_argument("--latency-ms", type=_finite(0.0, 60000.0), default=0.0, help="one-way latency (ms)")
    ap.add_argument("--jitter-ms", type=_finite(0.0, 60000.0), default=0.0, help="latency jitter +- (ms)")
    ap.add_argument("--signing-key", default=None, help="32-byte MAVLink 2 signing key as 64 hex digits")
    ap.add_argument("--capacity", type=int, default=1000, help="items per mission type")
    ap.add_argument("--boot-no-space-s", type=_finite(0.0, 1e6), default=None,
                    help="ArduPilot: answer NO_SPACE for this many simulated seconds after the "
                         "first client (default 1.6, as real SITL; 0 = off)")
    ap.add_argument("--speedup", type=_finite(0.0, 1e5, lo_open=True), default=1.0, help="simulated seconds per wall second")
    ap.add_argument("--seed", type=int, default=0, help="seed of the fault generators, turbulence and gusts")
    ap.add_argument("--wind", type=_wind, action="append", default=[],
                    metavar="[SYSID=]SPEED,FROM_DEG[,TURB[,GUST]]",
                    help="wind for every vehicle (or one, with SYSID=): m/s, the direction it blows "
                         "from (deg), turbulence as SITL's SIM_WIND_TURB (m/s), gust peak (m/s); "
                         "e.g. --wind 7,250,1.5 --wind 2=12,70")
    ap.add_argument("--wind-full-alt-m", type=_finite(0.0, 1e5), default=60.0,
                    help="height above home (m) of the full wind, weaker below by sqrt(h / this) "
                         "as SITL's SIM_WIND_T_ALT (default 60; 0 = the same at every height)")
    ap.add_argument("--slow", type=_fault("slow", "SYSID=MAX_M_S,FOR_S[,AFTER_ARM_S]", 1),
                    action="append", default=[], metavar="SYSID=MAX_M_S,FOR_S[,AFTER_ARM_S]",
                    help="fault: vehicle SYSID flies at most MAX_M_S for FOR_S simulated s, from "
                         "AFTER_ARM_S simulated s after it arms (default 0)")
    ap.add_argument("--stall", type=_fault("stall", "SYSID=FOR_S[,AFTER_ARM_S]", 0),
                    action="append", default=[], metavar="SYSID=FOR_S[,AFTER_ARM_S]",
                    help="fault: vehicle SYSID loiters where it is for FOR_S simulated s, from "
                         "AFTER_ARM_S simulated s after it arms (default 0; once in the air)")
    return ap


def _winds(args) -> dict[int, Wind]:
    """{sysid: Wind} of --wind (the last for all, then the per-vehicle ones) and --wind-full-alt-m."""
    everyone = [w for s, w in args.wind if s is None]
    base = everyone[-1] if everyone else Wind()
    out = {s: base for s in args.sysids}
    out.update({s: w for s, w in args.wind if s is not None})
    return {s: w.updated(full_alt_m=args.wind_full_alt_m) for s, w in out.items()}


def _weather_lines(args, winds: dict[int, Wind]) -> list[str]:
    """What the vehicles fly in, and the faults to come, for the start-up output."""
    out = []
    if any(not w.calm for w in winds.values()):
        kinds = {w.describe() for w in winds.values()}
        if len(kinds) == 1:
            out.append(f"wind: {kinds.pop()} (every vehicle)")
        else:
            out += [f"wind of vehicle {s}: {w.describe()}" for s, w in winds.items()]
    out += [f"fault of vehicle {s}: {f.describe()}" for s, f in args.slow + args.stall]
    return out


def _start_fleet(args, port: int, homes: dict, winds: dict) -> MockFleet:
    """The started fleet the arguments ask for (ValueError / OSError: nothing left running)."""
    fleet = MockFleet(sysids=args.sysids, personality=args.personality, port=port,
                      port_per_vehicle=args.port_per_vehicle, capacity=args.capacity,
                      signing_key=args.signing_key, boot_no_space_s=args.boot_no_space_s,
                      speedup=args.speedup, seed=args.seed, vehicle=args.vehicle,
                      params=dict(args.param), ready_s=args.ready_s, homes=homes, wind=winds)
    fleet.start()
    try:
        for s, _, hdg in args.home:  # boot heading, as SITL's --home
            fleet.vehicle(s).flight.body.heading_rad = math.radians(hdg)
        for s, f in args.slow + args.stall:
            try:
                if f.kind == "slow":
                    fleet.slow(s, f.max_speed_m_s, f.for_s, after_arm_s=f.after_arm_s)
                else:
                    fleet.stall(s, f.for_s, after_arm_s=f.after_arm_s)
            except ValueError as exc:
                raise ValueError(f"--{f.kind} for vehicle {s}: {exc}") from None
        fleet.set_faults(None, "both", loss=args.loss, duplicate=args.duplicate,
                         reorder=args.reorder, latency_ms=args.latency_ms, jitter_ms=args.jitter_ms)
    except ValueError:
        fleet.stop()
        raise
    return fleet


def _print_start(fleet: MockFleet, args, winds: dict) -> None:
    print(fleet.describe(), flush=True)
    extras = []
    if args.signing_key:
        extras.append("signing on")
    if args.loss or args.duplicate or args.reorder or args.latency_ms:
        extras.append(f"faults loss={args.loss} duplicate={args.duplicate} "
                      f"reorder={args.reorder} latency={args.latency_ms}+-{args.jitter_ms} ms")
    if extras:
        print("; ".join(extras), flush=True)
    for line in _weather_lines(args, winds):
        print(line, flush=True)
    print("running; Ctrl-C to stop", flush=True)


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 after Ctrl-C, 2 on bad arguments)."""
    args = build_parser().parse_args(argv)
    port = args.port if args.port is not None else (14540 if args.port_per_vehicle else 14550)
    homes = {s: h for s, h, _ in args.home}
    for option, ids in (("--home", homes), ("--wind", [s for s, _ in args.wind if s is not None]),
                        ("--slow", [s for s, _ in args.slow]), ("--stall", [s for s, _ in args.stall])):
        if set(ids) - set(args.sysids):
            print(f"sitl-mock: error: {option} for sysid {sorted(set(ids) - set(args.sysids))[0]}, "
                  f"not one of --sysids {','.join(map(str, args.sysids))}", file=sys.stderr)
            return 2
    winds = _winds(args)
    try:
        fleet = _start_fleet(args, port, homes, winds)
    except (ValueError, OSError) as exc:
        print(f"sitl-mock: error: {exc}", file=sys.stderr)
        return 2
    done = threading.Event()
    # Ctrl-C / SIGTERM set the event from here on: a signal right after the ports are printed
    # (before the wait below) used to raise KeyboardInterrupt outside it (exit 1, a traceback)
    signal.signal(signal.SIGINT, lambda *_: done.set())
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        _print_start(fleet, args, winds)
        while not done.wait(0.5):
            if fleet.errors:
                print(fleet.errors[-1], file=sys.stderr)
                return 1
    finally:
        fleet.stop()
    print("stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
