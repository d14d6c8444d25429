"""The ``gcs`` argument parser: argparse with one-line errors, numeric option types, every command."""
from __future__ import annotations

import argparse
import importlib
import math
import os

from ..link.fence_actions import CHOICES as FENCE_ACTIONS
from .help import Help, add_examples, version
from .output import EXIT_INPUT, _Fail
from .parser_separation import separation_options


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2; help with examples (:data:`gcs.cli.help.EXAMPLES`)."""

    def __init__(self, *a, **kw):
        kw.setdefault("formatter_class", Help)
        super().__init__(*a, **kw)

    def error(self, message):
        raise _Fail(EXIT_INPUT, f"{message} (see '{self.prog} --help')", prog=self.prog)


def _number(low: float, high: float = math.inf, *, low_open: bool = False):
    """An argparse type: a finite float in [low, high] (``low_open``: low excluded)."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        ok = math.isfinite(v) and (v > low if low_open else v >= low) and v <= high
        if not ok:
            rng = f"{'>' if low_open else '>='} {low:g}" + (f" and <= {high:g}" if math.isfinite(high) else "")
            raise argparse.ArgumentTypeError(f"must be a finite number {rng}, got {text}")
        return v
    return parse


def _integer(low: int, high: int, what: str):
    """An argparse type: an integer in ``low`` .. ``high``, ``what`` naming the range in errors."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"must be in {what}, got {text}")
        return v
    return parse


_seed = _integer(0, 2**63 - 1, "0 .. 2**63 - 1")  # a seed: what plan.json and numpy keep
_port = _integer(0, 65535, "0 .. 65535 (0: a free port)")  # a TCP port on 127.0.0.1


def _out_dir(text: str) -> str:
    """An argparse type: an output folder, absent (made when the first file is written) or a folder;
    a file there, or a file on the way to it, is refused before anything is planned or written."""
    if not text.strip():
        raise argparse.ArgumentTypeError("empty folder name")
    p = os.path.abspath(text)
    while not os.path.exists(p) and os.path.dirname(p) != p:
        p = os.path.dirname(p)
    if not os.path.isdir(p):
        where = "" if p == os.path.abspath(text) else f" ({p} on the way to it)"
        raise argparse.ArgumentTypeError(f"{text}: is a file{where}, expected a folder")
    return text


def _command(module: str, name: str):
    """The command function ``gcs.cli.<module>.<name>``, imported when its command runs: the
    commands that plan or fly load the planner and matplotlib, which ``gcs upload``, ``download``
    and ``clear`` must not wait for."""
    def run(args, out):
        return getattr(importlib.import_module(f"{__package__}.{module}"), name)(args, out)

    run.__name__ = run.__qualname__ = name
    return run


cmd_plan, cmd_export, cmd_fly = (_command("commands_plan", n) for n in ("cmd_plan", "cmd_export", "cmd_fly"))
cmd_upload = _command("commands_upload", "cmd_upload")
cmd_download, cmd_clear, cmd_setup_signing = (
    _command("commands_vehicle", n) for n in ("cmd_download", "cmd_clear", "cmd_setup_signing"))
cmd_replay, cmd_sitl, cmd_demo = (_command("commands_replay", n) for n in ("cmd_replay", "cmd_sitl", "cmd_demo"))
cmd_view = _command("commands_view", "cmd_view")
cmd_tracks = _command("commands_replay", "cmd_tracks")
cmd_fleet, cmd_status = (_command("commands_operator", n) for n in ("cmd_fleet", "cmd_status"))
cmd_sweep = _command("commands_sweep", "cmd_sweep")

_POSITIVE = _number(0.0, low_open=True)
_NONNEG = _number(0.0)


def _common(sp):
    sp.add_argument("--json", action="store_true", help="machine-readable result on stdout")
    sp.add_argument("-q", "--quiet", action="store_true", help="no progress bars")


def _planning(sp):
    sp.add_argument("--algorithm", choices=("mmaco-de", "mmaco", "aco"), help="override [algorithm] name")
    sp.add_argument("--seed", type=_seed, help="override [algorithm] seed (0 .. 2**63 - 1)")


def _link(sp, required=True):
    sp.add_argument("--connect", action="append", required=required, metavar="URL",
                    help="pymavlink connection string (udpout:HOST:PORT, tcp:HOST:PORT, /dev/ttyUSB0,57600...);"
                         " repeat for one per vehicle, in sysid order")
    sp.add_argument("--signing-key", metavar="HEX|FILE", help="MAVLink 2 signing key: 64 hex digits or a file")
    sp.add_argument("--timeout", type=_POSITIVE, default=5.0, metavar="S",
                    help="seconds to wait for each vehicle's heartbeat (default 5)")
    _tlog(sp)


def _tlog(sp):
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--tlog", metavar="PATH", help="flight log of every MAVLink message in and out (.tlog, read by "
                   "mavlogdump.py and MAVExplorer; default <output folder>/logs/<command>-<UTC time>.tlog, "
                   "out/logs/ for commands without --out)")
    g.add_argument("--no-tlog", action="store_true", help="write no flight log")


def _view_options(sp, port_option: str):
    """The web view's options (``gcs view``; ``gcs replay --view``)."""
    sp.add_argument(port_option, type=_port, default=0, metavar="PORT",
                    help="port of the page on 127.0.0.1 (default 0: a free one, printed)")
    sp.add_argument("--tiles", metavar="URL", help="a basemap under the map from a tile server: its URL "
                    "template with {z}, {x} and {y} (default: none, the page works offline)")
    sp.add_argument("--warn-margin-m", type=_NONNEG, default=0.0, metavar="M",
                    help="warn of a pair within d_ss(t) + this many metres (default 0: within d_ss)")
    sp.add_argument("--open", action="store_true", help="open the page in the default browser")


def _limits(sp):
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--set-params", action="store_true",
                   help="write the vehicle parameters the missions need (WPNAV_SPEED_UP, ANGLE_MAX, "
                        "AIRSPEED_MAX, ROLL_LIMIT_DEG, TECS_CLMB_MAX...) instead of refusing them")
    g.add_argument("--no-limit-check", action="store_true",
                   help="upload without reading the vehicles' type and limits (vehicles that do not "
                        "answer parameters)")


def _sysid_option(sp):
    sp.add_argument("--sysid", action="append", metavar="N[,N...]",
                    help="vehicle system ids (default: every vehicle heard within --timeout)")


def _add_plan_export(sub):
    sp = sub.add_parser("plan", help="plan a scenario: table, plan.json and pictures")
    sp.add_argument("scenario", metavar="SCENARIO", help="scenario .toml")
    sp.add_argument("--out", type=_out_dir, metavar="DIR", help="output folder (default out/<scenario name>)")
    sp.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    _planning(sp)
    _common(sp)
    sp.set_defaults(func=cmd_plan)

    sp = sub.add_parser("export", help="write .waypoints, .plan and GeoJSON files")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR")
    sp.add_argument("--format", default="waypoints,plan,geojson", help="comma-separated: waypoints,plan,geojson")
    sp.add_argument("--out", type=_out_dir, required=True, metavar="DIR")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    _common(sp)
    sp.set_defaults(func=cmd_export)


def _add_vehicle_commands(sub):
    sp = sub.add_parser("upload", help="upload mission files, verified by download")
    sp.add_argument("files", nargs="+", metavar="FILES|DIR", help="uav<sysid>.waypoints / .plan / .txt (QGC WPL) files or a folder")
    sp.add_argument("--no-fence", dest="fence", action="store_false",
                    help="do not send fences (sent by default: a .plan's geoFence, else the no-fly zones "
                         "of the scenario the folder's plan.json names)")
    sp.add_argument("--fence-action", default="rtl", choices=FENCE_ACTIONS, metavar="ACTION",
                    help="what a vehicle does when it breaches its fence (FENCE_ACTION): rtl (default), report, "
                         "land, brake, smart-rtl (ArduCopter), guided (ArduPlane); the fence is switched on "
                         "(FENCE_ENABLE 1, FENCE_TYPE 4) and read back")
    sp.add_argument("--no-rally", dest="rally", action="store_false",
                    help="do not send rally points (sent by default: a .plan's rallyPoints, else the [[rally]] "
                         "points of the folder's scenario)")
    sp.add_argument("--fence-off", action="store_true",
                    help="send the fence but leave it off (FENCE_ENABLE 0, read back)")
    _link(sp)
    _limits(sp)
    _common(sp)
    sp.set_defaults(func=cmd_upload)

    for name, func, helptext in (("download", cmd_download, "download missions to uav<sysid>.waypoints"),
                                 ("clear", cmd_clear, "clear the vehicles' missions")):
        sp = sub.add_parser(name, help=helptext)
        _sysid_option(sp)
        if name == "download":
            sp.add_argument("--out", type=_out_dir, default=".", metavar="DIR",
                            help="folder for the files (default .)")
        _link(sp)
        _common(sp)
        sp.set_defaults(func=func)

    sp = sub.add_parser("setup-signing", help="install a MAVLink 2 signing key on vehicles (SETUP_SIGNING)",
                        description="Send SETUP_SIGNING with --signing-key to each vehicle and confirm it by a "
                        "HEARTBEAT signed with that key.  Send it on a port that accepts unsigned traffic "
                        "(ArduPilot's SERIAL0), or give the key the port needs now with --current-key.")
    _sysid_option(sp)
    sp.add_argument("--current-key", metavar="HEX|FILE", help="key to talk with now (default: unsigned)")
    _link(sp)
    _common(sp)
    sp.set_defaults(func=cmd_setup_signing)

    sp = sub.add_parser("fly", help="plan, check, export and upload to every vehicle in one step")
    sp.add_argument("scenario", metavar="SCENARIO")
    sp.add_argument("--out", type=_out_dir, metavar="DIR", help="output folder (default out/<scenario name>)")
    sp.add_argument("--view", action="store_true",
                    help="after the upload, watch the vehicles on a live page on 127.0.0.1 until Ctrl-C (their "
                         "missions are started from your transmitter or ground station)")
    _view_options(sp, "--view-port")
    _planning(sp)
    _link(sp)
    _limits(sp)
    _common(sp)
    sp.set_defaults(func=cmd_fly)


def add_on_stop(sp) -> None:
    """--on-stop (gcs.app.stop.OnStop's values)."""
    sp.add_argument("--on-stop", choices=("continue", "loiter", "rtl", "land"), default="continue",
                    help="what the vehicles are told when the command is stopped mid-flight (Ctrl-C, SIGTERM, "
                         "a lost link, an error): continue (default: they fly on; the command that brings them "
                         "home is printed), loiter, rtl or land; each confirmed by its HEARTBEAT")


def _add_replay(sub):
    sp = sub.add_parser("replay", help="upload, fly and check the flown tracks (SITL or mock vehicles)")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR", nargs="?",
                    help="a folder's own uav<sysid>.waypoints are flown as they are (with --check-only: the "
                         "recorded flight's plan, default the folder above the log's logs/)")
    sp.add_argument("--check-only", metavar="LOG.tlog",
                    help="fly nothing: rebuild the tracks of a recorded flight from its flight log and run the "
                         "checks on them (CSVs and pictures into --out, default <log name>_check/ beside it)")
    sp.add_argument("--mock", action="store_true",
                    help="fly on mock vehicles started in-process (its old name --sitl still works; real "
                         "ArduPilot SITL: gcs sitl, then --connect)")
    # the old name of --mock: still works, and says so on stderr
    sp.add_argument("--sitl", dest="sitl_alias", action="store_true", help=argparse.SUPPRESS)
    sp.add_argument("--speedup", type=_number(0.0, 1e5, low_open=True), default=None,
                    help="simulated seconds per wall second (mock: its speed; SITL: sets the timeouts); default "
                         "100, on mock vehicles 20 for a scenario with [[threat]] tables (a re-plan takes wall "
                         "seconds in which a sped-up vehicle flies on)")
    sp.add_argument("--out", type=_out_dir, metavar="DIR", help="output folder (default: DIR itself, or out/<name>)")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    sp.add_argument("--no-pictures", action="store_true", help="the track CSVs and checks only, no PNG pictures")
    sp.add_argument("--alt-tolerance-m", type=_NONNEG, default=10.0, help="slack of clearance and z_max (default 10)")
    sp.add_argument("--separation-tolerance-m", type=_NONNEG, default=25.0, help="slack under d_ss(t) (default 25)")
    sp.add_argument("--spread-tolerance-s", type=_NONNEG, default=15.0,
                    help="arrival spread allowed beyond the plan's (default 15)")
    sp.add_argument("--deviation-tolerance-m", type=_NONNEG, default=60.0,
                    help="distance from the planned path allowed beyond the acceptance radius (default 60)")
    sp.add_argument("--time-limit-s", type=_POSITIVE, metavar="S",
                    help="simulated (vehicle) seconds each vehicle may take from its start to its goal "
                         "(default: 1.5 x (the plan's duration + take-off climb) + 120, extended for a slower "
                         "vehicle still making progress); the wall-clock bound is it / the measured speed-up")
    sp.add_argument("--view", action="store_true",
                    help="serve the flight's page live on 127.0.0.1 while it flies (its address is printed)")
    sp.add_argument("--view-wait-s", type=_NONNEG, default=0.0, metavar="S",
                    help="with --view: wait up to S seconds for the page to be opened before flying (default 0)")
    sp.add_argument("--view-keep-s", type=_NONNEG, default=0.0, metavar="S",
                    help="with --view: keep serving the page S seconds after the replay (Ctrl-C ends it sooner; "
                         "default 0)")
    _view_options(sp, "--view-port")
    separation_options(sp, _POSITIVE, _NONNEG)
    _link(sp, required=False)
    _limits(sp)
    add_on_stop(sp)
    _common(sp)
    sp.set_defaults(func=cmd_replay)

    sp = sub.add_parser("view", help="the map in the browser: a scenario, a plan, a replayed or logged flight (until "
                        "Ctrl-C)", description="Serve the web view on 127.0.0.1: the terrain, paths, zones and threats, "
                        "and a recorded flight (replay tracks, a flight log) on a time slider; live: gcs replay --view.")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR|LOG.tlog", help="a folder shows its replay's tracks, "
                    "else its newest logs/*.tlog; a .tlog its flight, over the plan of the folder above logs/")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    _view_options(sp, "--port")
    _common(sp)
    sp.set_defaults(func=cmd_view)


_FLEET = (("rtl", "return to launch (RTL), confirmed by each vehicle's HEARTBEAT"),
          ("land", "land where they are (copters: LAND; a plane is refused, it has no LAND mode)"),
          ("loiter", "hold where they are (LOITER)"),
          ("resume", "fly the mission on from the current item (AUTO)"),
          ("arm", "arm (COMMAND_ACK, then the HEARTBEAT's armed flag)"),
          ("disarm", "disarm (refused in the air unless --force)"),
          ("mode", "change to mode NAME (pymavlink's names: AUTO, GUIDED, RTL, LOITER, FBWA...)"))


def _add_operator(sub):
    for name, helptext in _FLEET:
        sp = sub.add_parser(name, help=helptext, description=f"{helptext[0].upper()}{helptext[1:]}, every vehicle heard on the link or "
                            "those of --sysid; one line per vehicle; exit 0 when every one confirmed it, 3 otherwise.",
                            epilog="examples:\n"
                            f"  gcs {name}{' LOITER' if name == 'mode' else ''} --connect udpout:127.0.0.1:14550\n"
                            f"  gcs {name}{' GUIDED' if name == 'mode' else ''} --connect tcp:127.0.0.1:5760 --sysid 1,3")
        if name == "mode":
            sp.add_argument("name", metavar="NAME", help="mode name (case does not matter)")
        if name == "disarm":
            sp.add_argument("--force", action="store_true", help="disarm even in the air (the motors stop: it falls)")
        _sysid_option(sp)
        _link(sp)
        _common(sp)
        sp.set_defaults(func=cmd_fleet)
    sp = sub.add_parser("status", help="each vehicle's mode, armed, battery, position, mission item and link",
                        description="One table of every vehicle heard on the link (or those of --sysid), "
                        "once or live with --watch.",
                        epilog="examples:\n  gcs status --connect udpout:127.0.0.1:14550\n"
                        "  gcs status --connect udp://:14540 --watch --interval 2\n  gcs status --connect udp://:14540 --view out/s2")
    sp.add_argument("--watch", action="store_true", help="keep showing it (every --interval s) until Ctrl-C")
    sp.add_argument("--interval", type=_POSITIVE, default=1.0, metavar="S", help="seconds between views (default 1)")
    sp.add_argument("--view", metavar="PLAN|DIR", help="instead: the plan's vehicles on the live map until Ctrl-C")
    sp.add_argument("--scenario", metavar="FILE", help="with --view: the scenario of its plan.json")
    _view_options(sp, "--view-port")
    _sysid_option(sp)
    _link(sp)
    _common(sp)
    sp.set_defaults(func=cmd_status)


def _add_tracks(sub):
    sp = sub.add_parser("tracks", help="turn a flight log (.tlog) into the track CSVs and pictures of its flight")
    sp.add_argument("tlog", metavar="LOG.tlog", help="a flight log written by gcs replay / demo (--tlog)")
    sp.add_argument("plan", metavar="plan.json|DIR", nargs="?",
                    help="the flight's plan (default: the folder above the log's logs/, or the log's folder)")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of the plan (default: the one recorded in it)")
    sp.add_argument("--out", type=_out_dir, metavar="DIR", help="folder for the files (default <log name>/ beside it)")
    sp.add_argument("--no-pictures", action="store_true", help="the CSVs only")
    _common(sp)
    sp.set_defaults(func=cmd_tracks)


def _add_sitl_demo(sub):
    sp = sub.add_parser("sitl", help="start real ArduPilot SITL vehicles at a scenario's or plan's homes "
                        "(until Ctrl-C) and print the replay command")
    sp.add_argument("input", metavar="SCENARIO|plan.json|DIR")
    sp.add_argument("--vehicle", choices=("copter", "plane"), default="plane", help="default plane")
    sp.add_argument("--speedup", type=_number(0.0, 1000.0, low_open=True), default=10.0,
                    help="SITL --speedup (default 10)")
    sp.add_argument("--sitl-dir", metavar="DIR",
                    help="folder with arducopter / arduplane and copter.parm / plane.parm "
                         "(default $ARDUPILOT_SITL_DIR, else ../shared/ardupilot)")
    sp.add_argument("--scenario", metavar="FILE", help="scenario of a plan.json (default: the one recorded in it)")
    _common(sp)
    sp.set_defaults(func=cmd_sitl)

    sp = sub.add_parser("demo", help="the whole job on mock vehicles: paper scenario 2 planned, exported, "
                        "uploaded, verified, replayed and checked")
    sp.add_argument("--out", type=_out_dir, default=os.path.join("out", "demo"), metavar="DIR",
                    help="default out/demo")
    sp.add_argument("--speedup", type=_number(0.0, 1e5, low_open=True), default=None,
                    help="mock flight speed-up (default 200; 20 with threats: a re-plan takes wall seconds)")
    sp.add_argument("--scenario", metavar="FILE", help="another scenario than missions/paper_scenario2.toml")
    sp.add_argument("--dynamic", action="store_true",
                    help="fly missions/paper_scenario2_dynamic.toml: threats appear in flight, the touched "
                         "vehicles are re-planned and their missions swapped while they fly (replay.gif)")
    _tlog(sp)
    add_on_stop(sp)
    _common(sp)
    sp.set_defaults(func=cmd_demo)


def _add_sweep(sub):
    sp = sub.add_parser("sweep", help="many plans and Monte-Carlo flights on a Dask cluster: a Parquet table "
                        "(resumed when run again), a summary and pictures")
    sp.add_argument("spec", metavar="SPEC.toml", help="the sweep: scenarios x algorithms x seeds x overrides, flights")
    sp.add_argument("--out", type=_out_dir, metavar="DIR", help="results folder (default out/sweep/<spec file name>)")
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster (default: a local one)")
    g.add_argument("--workers", type=_integer(1, 1024, "1 .. 1024"), metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    sp.add_argument("--restart", action="store_true", help="delete the folder's earlier results first")
    sp.add_argument("--no-pictures", action="store_true", help="the table and summary only")
    _common(sp)
    sp.set_defaults(func=cmd_sweep)


def build_parser() -> argparse.ArgumentParser:
    """The ``gcs`` parser with every subcommand (docs/gen_cli.py generates docs/cli.md from it)."""
    p = _Parser(prog="gcs", description="Plan cooperative multi-UAV paths (MMACO-DE), export, upload and replay "
                "MAVLink missions.", epilog="exit codes: 0 ok, 1 a check failed, 2 bad input, "
                "3 vehicle unreachable or upload failed, 4 internal error, 130 interrupted (Ctrl-C), 143 stopped by SIGTERM")
    p.add_argument("--version", action="version", version=f"gcs (mmaco-gcs) {version()}, pymavlink {version('pymavlink')}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_plan_export(sub)
    _add_vehicle_commands(sub)
    _add_replay(sub)
    _add_tracks(sub)
    _add_operator(sub)
    _add_sitl_demo(sub)
    _add_sweep(sub)
    add_examples(sub)
    return p
