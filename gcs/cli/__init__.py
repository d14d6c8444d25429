"""The ``gcs`` command: plan, export, upload, download, clear, setup-signing, fly, replay, view, sitl,
demo, sweep.

Each subcommand parses its arguments, calls the application layer (:mod:`gcs.app`) and turns
its results into a printed table (or, with ``--json``, one JSON document on stdout) and an exit
code.  This package is the only code that does so.

Exit codes:

====  =====================================================================================
0     everything succeeded
1     a check failed: the plan failed, a mission broke a limit, a download did not match,
      a replayed track broke a check
2     bad input or usage: missing or malformed file, invalid scenario, wrong option
3     a vehicle problem: unreachable, upload rejected or failed, command refused
4     internal error (a bug: please report it with the message)
130   interrupted (Ctrl-C)
====  =====================================================================================

Every error is one line on stderr (``gcs <command>: error: ...``), never a traceback.

The package: ``parser`` (build_parser, the argparse types; each command's module is imported
only when it runs), ``output`` (tables, JSON, the failure exception), ``plan_steps`` (planning
with a progress bar, the plan's table), ``steps`` (upload, limit-check, key and --sysid steps),
``commands_plan`` (plan, export, fly), ``commands_upload`` (upload), ``commands_vehicle``
(download, clear, setup-signing: none loads the planner or matplotlib), ``commands_replay``
(replay, sitl, demo), ``commands_view`` (view, and replay's --view), ``commands_sweep`` (sweep),
``signals`` (Ctrl-C for the commands that run until it) and ``entry`` (main: errors to exit codes).
"""
from __future__ import annotations

from .entry import main
from .output import EXIT_CHECK, EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, EXIT_VEHICLE
from .parser import build_parser

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_CHECK", "EXIT_INPUT", "EXIT_VEHICLE", "EXIT_INTERNAL"]
