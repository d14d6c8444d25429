"""ArduPilot's fence actions by name (``FENCE_ACTION``, from ``libraries/AC_Fence/AC_Fence.cpp``
@Values, commit 2598e9d4) and the ``FENCE_TYPE`` bit of the uploaded zones: plain tables, so
the command line can offer the names without loading the link (see
:mod:`gcs.link.fence_params`)."""
from __future__ import annotations

#: FENCE_TYPE bit of the uploaded inclusion / exclusion circles and polygons (AC_FENCE_TYPE_POLYGON)
TYPE_ZONES = 4
#: FENCE_ACTION value by vehicle kind and the name a user gives
ACTIONS = {"copter": {"report": 0, "rtl": 1, "land": 2, "smart-rtl": 3, "brake": 4},
           "plane": {"report": 0, "rtl": 1, "guided": 6}}
#: every name, in the order the help lists them
CHOICES = tuple(dict.fromkeys(n for table in ACTIONS.values() for n in table))
