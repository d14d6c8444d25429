"""An independent reader of QGC WPL 110 ``.waypoints`` files for the golden-file tests.

Written from the format's description (QGroundControl / Mission Planner: a ``QGC WPL 110`` header,
then one line per item of twelve tab-separated fields ``seq current frame command p1 p2 p3 p4 x y z
autocontinue``), sharing no code with ``gcs.mission.waypoints``, so a test that compares the
golden files with values derived from the plan does not read them with the code that wrote them.
Units as in the file: x / y latitude / longitude in degrees (or 0 for items without a position),
z metres in the item's frame.
"""
from __future__ import annotations

from dataclasses import dataclass

HEADER = "QGC WPL 110"


@dataclass(frozen=True)
class Line:
    """One item line, fields as the file states them."""

    seq: int
    current: int
    frame: int
    command: int
    p1: float
    p2: float
    p3: float
    p4: float
    x: float
    y: float
    z: float
    autocontinue: int


def read_wpl(path) -> list[Line]:
    """Every item line of ``path`` in file order; raises ValueError (with the line number) on a
    wrong header or a line that is not twelve numeric fields."""
    with open(path, encoding="ascii") as f:
        lines = f.read().split("\n")
    if lines[0].rstrip("\r") != HEADER:
        raise ValueError(f"{path}:1: header is {lines[0]!r}, expected {HEADER!r}")
    out = []
    for n, raw in enumerate(lines[1:], start=2):
        text = raw.rstrip("\r")
        if not text:
            continue
        f = text.split("\t")
        if len(f) != 12:
            raise ValueError(f"{path}:{n}: {len(f)} tab-separated fields, expected 12")
        ints = [int(f[i]) for i in (0, 1, 2, 3, 11)]
        out.append(Line(ints[0], ints[1], ints[2], ints[3], *(float(v) for v in f[4:11]), ints[4]))
    return out
