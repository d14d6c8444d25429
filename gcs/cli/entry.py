"""``main``: run a ``gcs`` command and turn every error into one line on stderr and an exit code."""
from __future__ import annotations

import json
import os
import sys

from ..app.errors import InputError
from ..flight.errors import ControlError
from ..mission.waypoints import WaypointsFileError
from .output import EXIT_CHECK, EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, EXIT_VEHICLE, _Fail, _Out, _json_default
from .parser import build_parser


def _raised(e: BaseException, module: str, name: str) -> bool:
    """Whether ``e`` is a ``module.name``, without importing ``module``: an error of a module that
    was never loaded cannot have been raised (``gcs upload`` must not load the planner to know)."""
    cls = getattr(sys.modules.get(module), name, None)
    return isinstance(cls, type) and isinstance(e, cls)


def _classify(e: BaseException) -> tuple[int, str] | None:
    """Exit code and message of a library error, None for an unexpected one."""
    if isinstance(e, _Fail):
        return e.code, str(e)
    if isinstance(e, (InputError, WaypointsFileError)) or _raised(e, "planner", "ScenarioError"):
        return EXIT_INPUT, str(e)
    if _raised(e, "gcs.mission.build", "MissionError"):
        return EXIT_CHECK, f"mission check failed: {e}"
    if isinstance(e, ControlError):
        return EXIT_VEHICLE, str(e)
    if isinstance(e, ModuleNotFoundError) and e.name == "serial":
        return EXIT_VEHICLE, "serial links need the pyserial package (pip install pyserial)"
    if isinstance(e, (ConnectionError, TimeoutError)):
        return EXIT_VEHICLE, f"connection failed: {e}"
    if isinstance(e, FileNotFoundError):
        return EXIT_INPUT, f"{e.filename}: no such file"
    if isinstance(e, PermissionError):
        return EXIT_INPUT, f"{e.filename}: permission denied"
    if isinstance(e, OSError) and e.filename is not None:  # a file or folder we read or write
        return EXIT_INPUT, f"{e.filename}: {e.strerror or e}"
    if isinstance(e, OSError):
        return EXIT_VEHICLE, f"connection error: {e.strerror or e}"
    if isinstance(e, ValueError):  # library argument checks (e.g. connections vs vehicles)
        return EXIT_INPUT, str(e)
    return None


def main(argv=None) -> int:
    """Run the ``gcs`` command; returns the exit code (see the module docstring)."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    command = "gcs"
    args = None
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_INPUT
        command = f"gcs {args.command}"
        out = _Out(args, args.command)
        try:
            code = args.func(args, out)
        finally:
            for line in out.after:
                out.print(line)
        if out.json:
            out.doc.setdefault("ok", code == EXIT_OK)
            out.doc["exit_code"] = code
            print(json.dumps(out.doc, default=_json_default), flush=True)
        return code
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except SystemExit as e:  # argparse --help / --version
        return int(e.code or 0) if isinstance(e.code, int) or e.code is None else EXIT_INPUT
    except BaseException as e:  # noqa: BLE001 - the one place that turns errors into exit codes
        got = _classify(e)
        if got is None:
            if os.environ.get("GCS_DEBUG"):
                raise
            got = (EXIT_INTERNAL, f"internal error: {type(e).__name__}: {e} (GCS_DEBUG=1 shows the traceback)")
        code, msg = got
        if isinstance(e, _Fail) and e.prog:
            command = e.prog
        msg = " ".join(str(msg).split())  # one line
        # --json is one document on stdout whatever failed, the arguments themselves included
        wants_json = getattr(args, "json", False) if args is not None else "--json" in argv
        if wants_json:
            name = getattr(args, "command", None) if args is not None else next(
                (a for a in argv if not a.startswith("-")), None)
            doc = {"command": name, "ok": False, "exit_code": code, "error": msg}
            if "out" in locals():
                doc = {**out.doc, **doc}
            print(json.dumps(doc, default=_json_default), flush=True)
        print(f"{command}: error: {msg}", file=sys.stderr, flush=True)
        return code
