"""The ``gcs`` command's help: the examples each command's help ends with, kept line by line, and
the installed versions (``gcs --version``)."""
from __future__ import annotations

import argparse
import importlib.metadata

__all__ = ["EXAMPLES", "Help", "add_examples", "version"]


class Help(argparse.HelpFormatter):
    """argparse's help, with an "examples:" epilog kept line by line."""

    def _fill_text(self, text, width, indent):
        if text.startswith("examples:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


EXAMPLES = {
    "plan": ["gcs plan missions/paper_scenario2.toml --out out/s2", "gcs plan my.toml --seed 7 --no-pictures"],
    "export": ["gcs export out/s2/plan.json --out out/s2", "gcs export missions/paper_scenario2.toml --format plan --out qgc"],
    "upload": ["gcs upload out/s2 --connect udpout:127.0.0.1:14550",
               "gcs upload out/s2/uav1.waypoints --connect tcp:127.0.0.1:5760 --set-params"],
    "download": ["gcs download --connect udpout:127.0.0.1:14550 --out out/check", "gcs download --connect udp://:14540 --sysid 2"],
    "clear": ["gcs clear --connect udpout:127.0.0.1:14550 --sysid 1,2"],
    "setup-signing": ["gcs setup-signing --connect tcp:127.0.0.1:5760 --signing-key key.hex --sysid 1"],
    "fly": ["gcs fly missions/paper_scenario2.toml --connect udpout:127.0.0.1:14550"],
    "replay": ["gcs replay out/s2 --mock --speedup 200",
               "gcs replay out/s2 --connect tcp:127.0.0.1:5760 --connect tcp:127.0.0.1:5770 --connect tcp:127.0.0.1:5780 "
               "--on-stop loiter",
               "gcs replay --check-only out/s2/logs/replay-20261225-065534.tlog"],
    "tracks": ["gcs tracks out/s2/logs/replay-20261225-065534.tlog", "gcs tracks flight.tlog out/s2 --out tracks"],
    "sitl": ["gcs sitl missions/paper_scenario2.toml --vehicle plane --speedup 20"],
    "demo": ["gcs demo", "gcs demo --dynamic --out out/dyn"],
    "view": ["gcs view out/s2", "gcs view out/s2/logs/replay-20261225-101500.tlog",
             "gcs view missions/paper_scenario2.toml --open"],
    "sweep": ["gcs sweep missions/sweep_small.toml", "gcs sweep big.toml --scheduler tcp://10.0.0.5:8786 --out out/big"],
}


def add_examples(sub) -> None:
    """Each command's help ends with its examples (the operator's commands have their own)."""
    for name, sp in sub.choices.items():
        if name in EXAMPLES and not sp.epilog:
            sp.epilog = "examples:\n" + "\n".join(f"  {e}" for e in EXAMPLES[name])


def version(dist: str = "mmaco-gcs") -> str:
    """The installed version of ``dist`` ("unknown" when it is not installed as a package)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"
