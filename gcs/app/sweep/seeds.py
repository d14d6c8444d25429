"""Every random draw of a sweep's run flows from one seed: the spec's hash and the run's key, so
a run draws the same whichever worker runs it, in whatever order, on however many workers.

A plan's seed is the spec's own (``seeds``), as ``gcs plan --seed`` takes it, so a sweep's plan is
the plan ``gcs plan`` makes; a Monte-Carlo flight's draws (wind, delays, link loss, the mock's
gusts and lost datagrams) come from :func:`run_seed`.
"""
from __future__ import annotations

import hashlib


def run_seed(spec_hash: str, key: str) -> int:
    """A 63-bit seed from the spec's hash and a run's key (sha256: no two keys share a stream)."""
    digest = hashlib.sha256(f"{spec_hash}:{key}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1
