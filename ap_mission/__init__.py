"""What ArduPilot's AP_Mission keeps of a mission item: one model for the ground station's
verification by download (``gcs.mission.verify``) and for the mock vehicles' storage
(``sitl_mock.storage``), so the two cannot disagree.

ArduPilot packs every item into a 15-byte ``Mission_Command`` (a uint16 ``p1`` and 12 bytes of
per-command content, or a location) and rebuilds a MISSION_ITEM_INT from it on download.
:func:`refusal` says whether a build accepts an item and, if not, with which
MAV_MISSION_RESULT; :func:`stored` is what a download then reports.  Fences
(MAV_MISSION_TYPE_FENCE) likewise: :func:`fence_refusal`, :func:`fence_problem` (the whole
fence, checked when its upload completes) and :func:`fence_stored` (:mod:`ap_mission.fence`), and
rally points (MAV_MISSION_TYPE_RALLY): :func:`rally_refusal`, :func:`rally_stored`
(:mod:`ap_mission.rally`).  The rules
(:mod:`ap_mission.commands`, the C conversions in :mod:`ap_mission.cnum`) are derived from
ArduPilot's ``libraries/AP_Mission/AP_Mission.cpp`` and ``AP_Mission.h`` (commit 2598e9d4, the
source of the SITL builds in ``../shared/ardupilot``) and held to real ArduCopter and ArduPlane
SITL by ``tests/sitl/test_contract_stored.py``.  It knows only pymavlink (the ``ardupilotmega``
dialect, whose names cover ArduPilot's own commands such as DO_AUX_FUNCTION): neither ``gcs``
nor ``sitl_mock``.
"""
from .commands import RULES, Rule
from .fence import FENCE_COMMANDS, fence_problem, fence_refusal, fence_stored
from .rally import rally_refusal, rally_stored
from .stored import (ALT_MAX_M, COPTER, PLANE, has_location, known, refusal, result_name, stored,
                     stored_alt)

__all__ = ["FENCE_COMMANDS", "fence_problem", "fence_refusal", "fence_stored", "rally_refusal", "rally_stored", "RULES", "Rule", "ALT_MAX_M", "COPTER", "PLANE", "has_location", "known", "refusal",
           "result_name", "stored", "stored_alt"]
