"""The separation monitor's options of ``gcs replay`` (gcs.flight.sepmon): on, how far ahead, what margin, which actions."""
from __future__ import annotations

import argparse

SEPARATION_ACTIONS = ("retime", "hold", "layer")


def _actions(text: str) -> tuple[str, ...]:
    got = tuple(a.strip() for a in text.split(",") if a.strip())
    if not got or set(got) - set(SEPARATION_ACTIONS):
        raise argparse.ArgumentTypeError(f"{text!r}: give some of {','.join(SEPARATION_ACTIONS)}")
    return got


def separation_options(sp, POSITIVE, NONNEG):
    """The separation monitor's options (``gcs replay``: gcs.flight.sepmon); ``POSITIVE``, ``NONNEG``:
    the parser's number types."""
    sp.add_argument("--separation-monitor", action="store_true", help="fly with the separation monitor: it "
                    "predicts every pair's distance and re-times, holds or climbs a vehicle before d_ss(t) would break")
    sp.add_argument("--separation-horizon-s", type=POSITIVE, default=60.0, metavar="S", help="how far ahead it predicts (default 60)")
    sp.add_argument("--separation-margin-m", type=NONNEG, default=50.0, metavar="M", help="it acts within d_ss(t) + M (default 50)")
    sp.add_argument("--separation-actions", type=_actions, default=SEPARATION_ACTIONS, metavar="LIST",
                    help="what the monitor may do, tried in this order: retime,hold,layer (default all three)")
