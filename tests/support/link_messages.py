"""Messages of the link tests, packed and parsed by pymavlink as a vehicle sends them (headers
carry the source system), and the mission items they carry."""
from __future__ import annotations

import math

from gcs.dialect import MAV
from gcs.mission.items import MissionItem

__all__ = ["wire", "item", "items", "req", "ack", "types", "count_msg", "item_msg"]


def wire(msg, sysid=1, comp=1):
    """Pack ``msg`` as system ``sysid`` would and parse it back (a message with a header)."""
    enc = MAV.MAVLink(None, srcSystem=sysid, srcComponent=comp)
    buf = msg.pack(enc)
    dec = MAV.MAVLink(None)
    out = dec.parse_buffer(buf)
    assert out and len(out) == 1
    return out[0]


def item(seq, lat=473977000, lon=85456000, alt=50.0, frame=6, cmd=16, p1=0.0):
    return MissionItem(seq, frame, cmd, 0, 1, p1, 2.0, 0.0, math.nan, lat + seq, lon - seq,
                       alt + seq * 0.1)


def items(n):
    return tuple(item(i) for i in range(n))


def req(seq, int_=True, sysid=1, target=255, mtype=0):
    cls = MAV.MAVLink_mission_request_int_message if int_ else \
        MAV.MAVLink_mission_request_message
    return wire(cls(target, 190, seq, mtype), sysid)


def ack(t=0, sysid=1, target=255, mtype=0):
    return wire(MAV.MAVLink_mission_ack_message(target, 190, t, mtype), sysid)


def types(msgs):
    return [m.get_type() for m in msgs]


def count_msg(n, sysid=1, mtype=0):
    return wire(MAV.MAVLink_mission_count_message(255, 190, n, mtype), sysid)


def item_msg(it, sysid=1):
    return wire(it.to_message(MAV.MAVLink(None), 255, 190), sysid)
