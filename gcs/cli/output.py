"""Output of the ``gcs`` commands: the failure exception, tables, number formatting, JSON."""
from __future__ import annotations

import math
import os
import sys

import numpy as np
from tqdm import tqdm

EXIT_OK, EXIT_CHECK, EXIT_INPUT, EXIT_VEHICLE, EXIT_INTERNAL = 0, 1, 2, 3, 4


class _Fail(Exception):
    def __init__(self, code: int, message: str, prog: str | None = None):
        super().__init__(message)
        self.code = code
        self.prog = prog


class _Out:
    def __init__(self, args, command: str):
        self.json = bool(getattr(args, "json", False))
        self.quiet = bool(getattr(args, "quiet", False)) or self.json
        self.command = command
        self.doc: dict = {"command": command}
        self.after: list[str] = []  # lines printed when the command ends, failed or not (the flight log)

    def print(self, text: str = "") -> None:
        if not self.json:
            print(text, flush=True)

    def bar(self, **kw):
        mode = os.environ.get("GCS_PROGRESS", "auto")
        show = not self.quiet and mode != "never" and (mode == "always" or sys.stderr.isatty())
        return tqdm(file=sys.stderr, disable=not show, leave=True, dynamic_ncols=True, mininterval=0.2, **kw)


def _table(rows: list[list], header: list[str]) -> str:
    cells = [header] + [[str(c) for c in r] for r in rows]
    w = [max(len(r[i]) for r in cells) for i in range(len(header))]
    line = lambda r: "  ".join(c.rjust(w[i]) if i else c.ljust(w[i]) for i, c in enumerate(r))  # noqa: E731
    return "\n".join([line(cells[0]), "  ".join("-" * x for x in w)] + [line(r) for r in cells[1:]])


def _f(x, fmt=".2f", none="-"):
    return none if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _num(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def _metres(km):
    """km -> m for display; None when not finite; float noise under 1 mm shows as 0, not -0."""
    if km is None or not math.isfinite(km):
        return None
    m = 1000.0 * km
    return 0.0 if abs(m) < 1e-3 else m


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
