"""One place loads pymavlink in gcs: gcs/dialect.py (MAVLink 2 and the dialect); every other
module takes ``MAV`` (and ``mavutil``) from it, so the dialect has one name and MAVLINK20 is set
once (issue 19)."""
from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _imports_pymavlink(tree) -> bool:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "pymavlink" for a in node.names):
            return True
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "pymavlink":
            return True
    return False


def test_only_gcs_dialect_loads_pymavlink_and_sets_mavlink20():
    offenders = []
    for path in sorted((ROOT / "gcs").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == "gcs/dialect.py":
            continue
        text = path.read_text()
        if _imports_pymavlink(ast.parse(text)) or "MAVLINK20" in text:
            offenders.append(rel)
    assert offenders == []


def test_the_dialect_is_common_and_mavlink2():
    from pymavlink.dialects.v20 import common

    from gcs import dialect

    assert dialect.MAV is common
    assert dialect.mavutil.mavlink.WIRE_PROTOCOL_VERSION == "2.0"
    assert dialect.ARDUPILOT.EKF_POS_HORIZ_ABS  # ArduPilot's own names, where a flight reads them
