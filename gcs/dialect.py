"""The one place gcs loads pymavlink: MAVLink 2 and the dialect, for every part (mission, link,
flight) to import from.

* ``MAV``: the common dialect (``pymavlink.dialects.v20.common``): the messages we build, the
  enums we compare with (``MAV.MAV_CMD_NAV_WAYPOINT``, ``MAV.MAV_MISSION_TYPE_MISSION``...), and
  a parser for raw frames (``MAV.MAVLink(None)``).
* ``ARDUPILOT``: ArduPilot's own dialect, for the few ArduPilot-only names a flight reads
  (``EKF_STATUS_REPORT`` and its flags); imported on first use.
* ``mavutil``: pymavlink's connections and mode mappings (``mavutil.mode_mapping_byname``,
  ``mavutil.px4_map``); imported on first use (0.2 s), so the mission files and encodings do not
  pay for it.  Its connections parse with mavutil's own dialect, a superset of both above.

``MAVLINK20=1`` is set here, before ``pymavlink.mavutil`` can be imported by anyone: MAVLink 2
(the MISSION_ITEM_INT extensions, signing) whichever module comes first.
"""
from __future__ import annotations

import importlib
import os

os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import common as MAV  # noqa: E402  (after MAVLINK20)

__all__ = ["MAV", "ARDUPILOT", "mavutil"]

_LAZY = {"mavutil": "pymavlink.mavutil", "ARDUPILOT": "pymavlink.dialects.v20.ardupilotmega"}


def __getattr__(name: str):
    """``mavutil`` and ``ARDUPILOT`` on first use (PEP 562): they cost start-up time only where
    they are needed (a link, a flight)."""
    if name in _LAZY:
        module = importlib.import_module(_LAZY[name])
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
