"""A test oracle independent of gcs.mission.verify: does a downloaded ArduPilot mission hold what was sent,
at the precision ArduPilot stores?  Written from the table of what real ArduCopter / ArduPlane
SITL read back (../shared/ardupilot/README.md and our own raw-pymavlink probe), deliberately
looser than gcs.mission.verify's per-command rules so it cannot share their mistakes:

* item 0 is the vehicle's home (skipped);
* command, latitude and longitude exact (degE7);
* altitude within 1 cm (+ float32 rounding) for commands with a location;
* frame of a location command: 5 -> 0, 6 -> 3, 11 -> 10 (or as sent); others are not stored;
* each param reads back as sent (float32), as its whole part (clamped to 0..255 for a byte
  field), as 0 (not stored), or, for NAV_LAND param4, as +-1 (only its sign is stored).
"""
from __future__ import annotations

import math
import struct

NO_LOCATION = {178, 177, 20}  # DO_CHANGE_SPEED, DO_JUMP, RTL
FRAME = {5: 0, 6: 3, 11: 10}


def _f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def _param_ok(cmd, k, sent, got):
    if math.isnan(sent):
        return got == 0 or math.isnan(got)
    whole = float(math.trunc(sent))
    if got in (_f32(sent), 0.0, whole, float(min(255, max(0, whole)))):
        return True
    return cmd == 21 and k == 4 and got in (1.0, -1.0)


def ardupilot_diffs(sent, got):
    """Differences beyond ArduPilot's storage precision (empty: the vehicle holds ``sent``)."""
    if len(sent) != len(got):
        return [f"{len(got)} items held, {len(sent)} sent"]
    out = []
    for i, (a, b) in enumerate(zip(sent, got)):
        if i == 0:
            continue
        if a.command != b.command or b.seq != i:
            out.append(f"seq {i}: command/seq {a.command}/{i} != {b.command}/{b.seq}")
            continue
        if a.command not in NO_LOCATION:
            if (a.x, a.y) != (b.x, b.y):
                out.append(f"seq {i}: lat/lon {a.x},{a.y} != {b.x},{b.y}")
            if not abs(_f32(a.z) - b.z) <= 0.0101:
                out.append(f"seq {i}: z {a.z} != {b.z}")
            if b.frame not in (a.frame, FRAME.get(a.frame, a.frame)):
                out.append(f"seq {i}: frame {a.frame} != {b.frame}")
        for k in range(1, 5):
            pa, pb = getattr(a, f"param{k}"), getattr(b, f"param{k}")
            if not _param_ok(a.command, k, pa, pb):
                out.append(f"seq {i}: param{k} {pa} != {pb}")
    return out
