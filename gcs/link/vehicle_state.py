"""What a ground station knows of one vehicle from its telemetry: mode, armed, position, mission
item, battery and link quality (:class:`VehicleState`), as the operator's commands and the
stop reports print it.  Pure: fed messages and times of the session's clock.

Link quality is the share of the vehicle's messages that arrived, from the gaps in the MAVLink
sequence numbers of each of its components (a frame lost on the way leaves a gap), and how long
ago it was last heard.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..dialect import MAV, mavutil

__all__ = ["VehicleState", "mode_name", "kind_of", "COPTER_TYPES"]

ARMED = MAV.MAV_MODE_FLAG_SAFETY_ARMED
COPTER_TYPES = {MAV.MAV_TYPE_QUADROTOR, MAV.MAV_TYPE_HEXAROTOR, MAV.MAV_TYPE_OCTOROTOR, MAV.MAV_TYPE_TRICOPTER,
            MAV.MAV_TYPE_COAXIAL, MAV.MAV_TYPE_HELICOPTER, MAV.MAV_TYPE_DODECAROTOR, MAV.MAV_TYPE_DECAROTOR}


def kind_of(hb) -> str:
    """"plane", "copter" or "other" by a HEARTBEAT's MAV_TYPE (``gcs.flight`` calls it
    ``vehicle_kind``)."""
    if hb.type == MAV.MAV_TYPE_FIXED_WING:
        return "plane"
    return "copter" if hb.type in COPTER_TYPES else "other"


def mode_name(hb) -> str:
    """The mode a HEARTBEAT shows, by name (PX4's main / sub mode, ArduPilot's by vehicle type;
    the number where pymavlink has no name for it)."""
    mode = int(hb.custom_mode)
    if hb.autopilot == MAV.MAV_AUTOPILOT_PX4:
        for name, (_, main, sub) in mavutil.px4_map.items():
            if mode == main << 16 | sub << 24:
                return name
        return str(mode)
    names = {v: k for k, v in (mavutil.mode_mapping_byname(hb.type) or {}).items()}
    return names.get(mode, str(mode))


@dataclass
class VehicleState:
    """The last telemetry of vehicle ``sysid`` (times: the session's clock, s)."""

    sysid: int
    hb: object = None
    pos: object = None
    current: object = None
    sys_status: object = None
    home: object = None
    last_heard: float | None = None
    pos_at: float | None = None
    received: int = 0
    lost: int = 0
    _seq: dict = field(default_factory=dict)

    def update(self, msg, now: float) -> None:
        """Feed one message from this vehicle."""
        self.last_heard = now
        self._count(msg)
        t = msg.get_type()
        if t == "HEARTBEAT":
            if msg.type != MAV.MAV_TYPE_GCS and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID:
                self.hb = msg
        elif t == "GLOBAL_POSITION_INT":
            self.pos, self.pos_at = msg, now
        elif t == "MISSION_CURRENT":
            self.current = msg
        elif t == "SYS_STATUS":
            self.sys_status = msg
        elif t == "HOME_POSITION":
            self.home = msg

    def _count(self, msg) -> None:
        try:
            seq, comp = msg.get_seq(), msg.get_srcComponent()
        except (AttributeError, TypeError):
            return
        last = self._seq.get(comp)
        if last is not None:
            gap = (seq - last - 1) % 256
            if gap < 128:  # a larger "gap" is a duplicate or a reordering, not a loss
                self.lost += gap
        self._seq[comp] = seq
        self.received += 1

    # -- what it says ---------------------------------------------------------------------
    @property
    def heard(self) -> bool:
        return self.hb is not None

    @property
    def kind(self) -> str:
        return kind_of(self.hb) if self.hb is not None else "?"

    @property
    def armed(self) -> bool | None:
        return None if self.hb is None else bool(self.hb.base_mode & ARMED)

    @property
    def mode(self) -> str:
        return "?" if self.hb is None else mode_name(self.hb)

    @property
    def link_pct(self) -> float | None:
        """Share of its messages that arrived, % (None: too few to tell)."""
        n = self.received + self.lost
        return None if self.received < 2 else 100.0 * self.received / n

    def item(self) -> str:
        """'item 5/22' (MISSION_CURRENT; '-' where not heard)."""
        c = self.current
        if c is None:
            return "-"
        total = getattr(c, "total", 0)
        if not total or total == 0xFFFF:
            return f"item {c.seq}"
        return f"item {c.seq}/{total - 1}" if c.seq < total else f"mission done ({total - 1} items)"

    def position(self) -> str:
        """'-35.3632610,149.1652300 412 m above home' ('-' where not heard)."""
        p = self.pos
        if p is None:
            return "-"
        return f"{p.lat / 1e7:.7f},{p.lon / 1e7:.7f} {p.relative_alt / 1000.0:.0f} m above home"

    def battery(self) -> str:
        """'87 % 12.4 V' (SYS_STATUS; '-' where not reported)."""
        s = self.sys_status
        if s is None:
            return "-"
        parts = []
        if s.battery_remaining >= 0:
            parts.append(f"{s.battery_remaining} %")
        if s.voltage_battery not in (0, 0xFFFF):
            parts.append(f"{s.voltage_battery / 1000.0:.1f} V")
        return " ".join(parts) or "-"

    def link(self, now: float) -> str:
        """'99 % of messages, heard 0.2 s ago'."""
        if self.last_heard is None:
            return "never heard"
        pct = self.link_pct
        share = f"{pct:.0f} % of messages, " if pct is not None else ""
        return f"{share}heard {max(0.0, now - self.last_heard):.1f} s ago"

    def line(self) -> str:
        """'mode AUTO, armed, item 5/21, -35.36,149.16 412 m above home'."""
        if self.hb is None:
            return "not heard"
        armed = "armed" if self.armed else "disarmed"
        return f"mode {self.mode}, {armed}, {self.item()}, {self.position()}"

    def to_dict(self, now: float) -> dict:
        p = self.pos
        return {"sysid": self.sysid, "kind": self.kind, "mode": self.mode if self.hb else None,
                "armed": self.armed, "item": None if self.current is None else int(self.current.seq),
                "lat_deg": None if p is None else p.lat / 1e7, "lon_deg": None if p is None else p.lon / 1e7,
                "rel_alt_m": None if p is None else p.relative_alt / 1000.0, "battery": self.battery(),
                "link_pct": self.link_pct,
                "heard_s_ago": None if self.last_heard is None else now - self.last_heard}
