"""The strict comparison of an uploaded and a downloaded mission (a test oracle, not the
verification: :func:`gcs.mission.verify.compare_mission` knows what each firmware keeps)."""
from __future__ import annotations

from dataclasses import replace
from typing import Sequence

from ..mission.items import MissionItem
from ..dialect import MAV
from ..mission.verify import compare_exact

__all__ = ["compare_items", "ARDUPILOT_FRAME_ALIASES"]

# ArduPilot reports frames without the _INT suffix on download.
ARDUPILOT_FRAME_ALIASES = {
    MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV.MAV_FRAME_GLOBAL_INT: MAV.MAV_FRAME_GLOBAL,
    MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}


def compare_items(sent: Sequence[MissionItem], got: Sequence[MissionItem], *,
                  ardupilot: bool = False, compare_current: bool = False) -> list[str]:
    """Differences between an uploaded and a downloaded mission (empty list: equal), strictly:
    every field exact after float32 rounding (``current`` only with ``compare_current``).
    With ``ardupilot``: seq 0 is the vehicle's home and not compared, frames 6/5/11 read back
    as 3/0/10 count as equal.  Verification uses :func:`gcs.mission.verify.compare_mission`, which
    knows what each firmware keeps; this is the strict test oracle."""
    if not ardupilot:
        return [str(d) for d in compare_exact(sent, got, compare_current=compare_current)]
    diffs = []
    if len(sent) != len(got):
        return [f"{len(got)} items downloaded, {len(sent)} uploaded"]
    for i, (a, b) in enumerate(zip(sent, got)):
        if i == 0:
            continue
        a = replace(a, seq=0, frame=ARDUPILOT_FRAME_ALIASES.get(a.frame, a.frame))
        b = replace(b, seq=0, frame=ARDUPILOT_FRAME_ALIASES.get(b.frame, b.frame))
        diffs += [str(replace(d, seq=i)) for d in compare_exact([a], [b],
                                                               compare_current=compare_current)]
    return diffs
