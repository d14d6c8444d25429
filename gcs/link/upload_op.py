"""Upload one mission to one vehicle (MISSION_COUNT, an item per request, the final ACK).

Pure: fed messages and times (seconds of an injected clock), returns the messages to send.
"""
from __future__ import annotations

import enum
import math
from dataclasses import replace
from typing import Callable, Sequence

from ..mission.encoding import command_name
from ..mission.items import MissionItem
from ..dialect import MAV
from .results import UploadResult, result_from_ack
from .settings import UploadSettings
from .transfer import Transfer, opaque_id_of, to_us

__all__ = ["UploadOp", "UploadState"]

#: ArduPilot's answers to an item that comes while no upload is open (MAV_MISSION_ERROR) and to
#: its own upload timeout (OPERATION_CANCELLED): stale while our MISSION_COUNT is unanswered
_STALE_BEFORE_REQUEST = frozenset({MAV.MAV_MISSION_ERROR, MAV.MAV_MISSION_OPERATION_CANCELLED})


class UploadState(enum.Enum):
    """Where an :class:`UploadOp` is: not started, MISSION_COUNT sent (no request yet), items
    requested, waiting out a booting vehicle's NO_SPACE."""

    IDLE = "idle"
    COUNT = "count"
    ITEMS = "items"
    NO_SPACE_WAIT = "no space wait"


class UploadOp(Transfer):
    """Upload ``items`` (seq 0..n-1) to one vehicle.

    Accepted only with MISSION_ACK ACCEPTED after every seq was requested.  Every request
    (MISSION_REQUEST or MISSION_REQUEST_INT, duplicates included) is answered with
    MISSION_ITEM_INT; MISSION_COUNT is re-sent while no request comes; the last item is re-sent
    after a stall; NO_SPACE before any request is retried for ``no_space_retry_s`` when the
    vehicle may still be booting (``boot_retry``); INVALID_SEQUENCE is not terminal on
    ArduPilot or a vehicle whose autopilot is not yet known (``ardupilot``), nor are
    MAV_MISSION_ERROR and OPERATION_CANCELLED before its first request (answers to an earlier
    attempt's items), and there a request for any seq but 0 is an earlier transfer's, ignored.
    With ``lookahead`` a mid-mission re-send carries the next item
    too; a request the vehicle makes after such an item counts it as taken (vehicles take
    items in order), and the final ACK after it is accepted.  A request for the item sent
    less than the duplicate window ago is not answered again (see :class:`UploadSettings`).
    With ``lookahead`` on a lossy link the upload is windowed (:meth:`_window_request`): up
    to ``window`` items ahead of the vehicle's latest request are in flight, and a timeout
    re-sends from that request on (go-back-N), so the item the vehicle waits for is in every
    re-send and a lost request costs nothing.  ``after_transfer``: it follows an upload cut
    off mid-way (a stop), whose item requests may still arrive: those before the vehicle's
    first request for seq 0 are not answered.
    """

    name = "upload"

    def __init__(self, sysid, items: Sequence[MissionItem], settings: UploadSettings,
                 rtt=None, mission_type: int = MAV.MAV_MISSION_TYPE_MISSION, boot_retry: bool = False,
                 ardupilot: bool = False, progress: Callable[[int, int], None] | None = None,
                 lookahead: bool = False, after_transfer: bool = False):
        super().__init__(sysid, settings, rtt, mission_type)
        self.after_transfer = after_transfer  # sent while an interrupted upload's traffic may be on its way
        self.items = tuple(it if it.seq == i and it.mission_type == mission_type
                           else replace(it, seq=i, mission_type=mission_type)
                           for i, it in enumerate(items))
        self.boot_retry = boot_retry
        self.ardupilot = ardupilot
        self.progress = progress
        self.requested: set[int] = set()
        self.highest = -1
        self.last_sent: int | None = None
        self.state = UploadState.IDLE
        self.opaque_id = 0
        self.premature_ack = False
        self.no_space_since: float | None = None
        self.no_space_definitive = False
        self.lookahead = lookahead
        self.answered_at: dict[int, float] = {}  # seq -> when last sent to a request (s)
        self.presented: set[int] = set()  # items sent ahead, unasked
        self.sent_hi = -1  # highest seq sent so far
        self.sends: dict[int, int] = {}  # seq -> copies sent
        self.sent_at: dict[int, float] = {}  # seq -> when its last copy went out (s)

    @property
    def count(self) -> int:
        return len(self.items)

    def _count_msg(self):
        return MAV.MAVLink_mission_count_message(self.sysid, self.comp, self.count,
                                                      self.mission_type)

    def item_msg(self, seq: int):
        """MISSION_ITEM_INT for ``seq`` (also answers a stray request after this transfer)."""
        it = self.items[seq]
        return MAV.MAVLink_mission_item_int_message(
            self.sysid, self.comp, it.seq, it.frame, it.command, it.current, it.autocontinue,
            it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type)

    def _items_out(self, seqs, now: float | None = None) -> list:
        out = []
        for seq in seqs:
            out.append(self.item_msg(seq))
            self.sends[seq] = self.sends.get(seq, 0) + 1
            self.sent_hi = max(self.sent_hi, seq)
            if now is not None:
                self.sent_at[seq] = now
        return out

    def _arm(self, now: float, fresh: bool) -> None:
        super()._arm(now, fresh)
        if self.state is UploadState.COUNT:
            # a vehicle already receiving ignores a copy (MAVSDK) or asks for item 0 again
            self._opener_soon(now)

    def _rto_floor(self) -> float | None:
        # windowed, a re-send early is harmless (a duplicate the vehicle drops or answers)
        return self.s.window_rto_min_s if self._windowed() else None

    def _windowed(self) -> bool:
        """Go-back-N (several items in flight): a vehicle that takes items in order, on a link
        that needs re-sends."""
        return self.lookahead and self.rtt.lossy

    def _duplicate_window(self) -> float:
        srtt = self.rtt.srtt
        return self.s.duplicate_window_s if srtt is None else min(self.s.duplicate_window_s,
                                                                  srtt / 2)

    def all_taken(self) -> bool:
        """Every seq was requested, or (the last) sent ahead after every one before it was."""
        if len(self.requested) == self.count:
            return True
        last = self.count - 1
        if self.lookahead and self.sent_hi == last:
            return True  # items go out in order: every one was sent (ahead or asked for)
        return (last in self.presented and len(self.requested) == last
                and last not in self.requested)

    def start(self, now):
        self.state = UploadState.COUNT
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._count_msg()]

    def on_message(self, msg, now):
        if self.done or self.state is UploadState.IDLE or not self._mine(msg):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_request(msg, now) if to_us(msg) else []
        if kind == "MISSION_ACK":
            return self._on_ack(msg, now) if to_us(msg) else []
        if kind == "STATUSTEXT":
            self._on_statustext(msg)
        return []

    def _on_request(self, msg, now) -> list:
        seq = int(msg.seq)
        if (self.ardupilot or self.after_transfer) and self.state is UploadState.COUNT and seq != 0:
            # ArduPilot's first request after MISSION_COUNT is for seq 0: any other is a
            # re-request of an earlier transfer (another mission's perhaps, or the one a stop cut
            # off: ``after_transfer``), sent before our MISSION_COUNT reached it; our re-sent
            # COUNT brings its request for 0.
            return []
        if seq >= self.count:
            return self._finish(UploadResult.PROTOCOL_ERROR,
                                f"vehicle requested seq {seq} of a {self.count}-item mission")
        if self._windowed():
            return self._window_request(seq, now)
        if seq == self.highest and seq in self.requested \
                and now - self.answered_at.get(seq, -1e9) < self._duplicate_window():
            return []  # the vehicle saw our item twice (a spurious re-send): no new chain
        if seq not in self.requested and seq > self.highest:
            # a request after items sent ahead: the vehicle took them (it takes items in order)
            self.requested.update(s for s in range(self.highest + 1, seq) if s in self.presented)
            if seq == self.highest + 1:
                # Samples the RTT if the last item went out once; the first request may
                # come on the vehicle's retry timer (ours or its request lost): a bound.
                self._progress(now, upper_bound=self.highest < 0)
            else:
                self._progress_unsampled(now)
            self.highest = seq
            self.last_sent = seq
            self._arm(now, fresh=True)
            if self.progress:
                self.progress(seq, self.count)
        elif seq == self.highest:
            # A duplicate: answer it, keep the stall timer as it is.  The vehicle re-requested
            # on its own timer, so the reply to this answer is no clean RTT sample (Karn's
            # rule for the vehicle's retransmissions).
            self._sent_at, self._sent_fresh = now, False
        self.requested.add(seq)
        self.state = UploadState.ITEMS
        self.answered_at[seq] = now
        return self._items_out([seq], now)

    def _window_request(self, seq: int, now: float) -> list:
        """A request on a lossy link to a vehicle that takes items in order: a request for a
        new seq says it holds every item below (a cumulative ACK); the window slides on.  A
        request for an item whose last copy went out more than a timeout ago means that copy
        was lost: re-send from it; one that comes more than a round trip after that copy, the
        item alone.  Echoes (a vehicle that re-requests on every item out of order) come
        within a timeout of our copy and change nothing more."""
        self.state = UploadState.ITEMS
        stale = now - self.sent_at.get(seq, -math.inf) >= min(self.rtt.rto(),
                                                              self.s.vehicle_timer_s)
        if seq > self.highest:
            prev = seq - 1
            self.requested.update(range(self.highest + 1, seq + 1))
            if self.highest < 0:
                self._progress(now, upper_bound=True)  # perhaps on the vehicle's timer
            elif self.sends.get(prev) == 1:  # Karn: only an item sent once is a sample
                self._sent_at, self._sent_fresh = self.sent_at[prev], True
                self._progress(now)
            else:
                self._progress_unsampled(now)
            self.highest = self.last_sent = seq
            self._arm(now, fresh=True)
            if self.progress:
                self.progress(seq, self.count)
            if stale:
                return self._go_back(now)
            end = min(self.count - 1, seq + self.s.window - 1)
            return self._items_out(range(max(seq, self.sent_hi + 1), end + 1), now)
        if seq == self.highest and stale:
            self._arm(now, fresh=False)  # the vehicle's own re-request: no RTT sample
            return self._go_back(now)
        if seq == self.highest and now - self.sent_at.get(seq, -math.inf) >= self._lone_after():
            # It still waits for this item, asked after our last copy could have reached it:
            # that copy was lost.  The item alone, at once: ArduPilot re-requests every second
            # of its own time and cancels after 8 (0.8 s of wall time for SITL at 10x), too
            # soon to wait for a whole window's timeout; one item brings no echoes.
            return self._items_out([seq], now)
        return []

    def _lone_after(self) -> float:
        """Seconds after our last copy of an item that a request for it means it was lost
        (a request sent before that copy arrived comes within about one round trip)."""
        srtt = self.rtt.srtt
        return self.s.duplicate_window_s if srtt is None else min(self.s.duplicate_window_s, srtt)

    def _progress_unsampled(self, now: float) -> None:
        self._consecutive, self._progress_at = 0, now

    def _go_back(self, now: float) -> list:
        """Items from the vehicle's latest request on, through one past the highest sent: the
        item it waits for is among them even when all its later requests were lost."""
        start = max(self.highest, 0)
        end = min(self.count - 1, max(self.sent_hi + 1, start + self.s.window - 1))
        return self._items_out(range(start, end + 1), now)

    def _on_ack(self, msg, now) -> list:
        ack = int(msg.type)
        if ack == MAV.MAV_MISSION_ACCEPTED:
            if self.all_taken():
                self.opaque_id = opaque_id_of(msg)
                if self.progress:
                    self.progress(self.count, self.count)
                return self._finish(UploadResult.ACCEPTED, f"{self.count} items accepted")
            # An ACCEPTED before every item was asked for: stale (a duplicate from an
            # earlier transfer) or a broken vehicle.  Never success; keep going.
            self.premature_ack = True
            return []
        res = result_from_ack(ack)
        if res is UploadResult.INVALID_SEQUENCE and self.ardupilot:
            return []  # ArduPilot: not terminal, it will re-request
        if self.ardupilot and self.state is UploadState.COUNT and ack in _STALE_BEFORE_REQUEST:
            # ArduPilot answers MISSION_COUNT with a request (or NO_SPACE / DENIED), never with
            # these: they answer items of an earlier attempt that reached it after it ended that
            # transfer (cancelled on its 8 s timer, or complete with its final ACK lost).  One
            # comes per item then in flight, so ending on it would end the next attempts too.
            return []
        if (res is UploadResult.NO_SPACE and not self.requested and self.boot_retry
                and not self.no_space_definitive):
            if self.no_space_since is None:
                self.no_space_since = now
            if now - self.no_space_since < self.s.no_space_retry_s:
                self.state = UploadState.NO_SPACE_WAIT
                self.deadline = now + self.s.no_space_backoff_s
                return []
        return self._finish(res, self._refusal(ack, res))

    def _refusal(self, ack: int, res: UploadResult) -> str:
        """The vehicle's own error, named, and the item it answered (the last one sent)."""
        e = MAV.enums["MAV_MISSION_RESULT"].get(ack)
        name = e.name if e is not None else f"MAV_MISSION_RESULT {ack}"
        seq = self.last_sent
        if seq is None or not 0 <= seq < self.count:
            return f"vehicle answered {res.value} ({name})"
        return f"vehicle refused item {seq} ({command_name(self.items[seq].command)}): {name}"

    def _on_statustext(self, msg) -> None:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii",
                                                                                  "replace")
        if text.startswith("Only ") and "items are supported" in text:
            try:
                n = int(text.split()[1])
            except ValueError:
                return
            if n > 0:  # a real capacity, not a vehicle still booting
                self.no_space_definitive = True
                self.message = text

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if self.state is UploadState.NO_SPACE_WAIT:
            self.retries += 1
            self.state = UploadState.COUNT
            self._progress_at = now
            self._arm(now, fresh=False)
            return [self._count_msg()]
        ended = self._give_up(now)
        if ended is not None:
            return ended
        self._retry(now)
        self._arm(now, fresh=False)
        if self.state is UploadState.COUNT or self.last_sent is None:
            # No item before the vehicle asked us for one: until then it may be in a transfer
            # with another ground station (MAVSDK would take our items into it).
            return [self._count_msg()]
        if self._windowed():
            return self._go_back(now)
        return self._resend(now)

    def _stalled(self) -> list:
        if self.premature_ack:
            return self._finish(UploadResult.PROTOCOL_ERROR,
                                "vehicle sent ACCEPTED before requesting every item")
        return self._finish(UploadResult.TIMEOUT,
                            f"stalled after {len(self.requested)}/{self.count} items "
                            f"({self._consecutive} re-sends)")

    def _give_up(self, now) -> list | None:
        """The end of this attempt when its re-sends are spent (a list), else None."""
        items = self.state is UploadState.ITEMS
        # One more re-send for each item after the vehicle's latest request: the more of its
        # requests would have been lost, the likelier it still waits for one of those items.
        final = self.s.final_resends + max(0, self.count - 1 - self.highest)
        if (items and self.all_taken()
                and self._consecutive >= final and not self.premature_ack):
            # Every item was taken and the last one re-sent unanswered: the final ACK was
            # lost and this vehicle does not repeat it (MAVSDK).
            return self._finish(UploadResult.TIMEOUT,
                                f"stalled after {self.count}/{self.count} items: no final "
                                f"MISSION_ACK after {self._consecutive} re-sends of the last")
        if (items and self.last_sent is not None and self.last_sent < self.count - 1
                and not self.lookahead
                and self._consecutive >= self.s.fast_resends + self.s.slow_resends):
            # Neither our copies nor the vehicle's own timer moved it on: it has most likely
            # forgotten the transfer (rebooted, cancelled).  A new attempt is faster.
            return self._stalled()
        if self._retry_allowed(now):
            return None
        if self.state is UploadState.COUNT and not self.premature_ack:
            return self._finish(UploadResult.TIMEOUT,
                                f"no MISSION_REQUEST after {self._consecutive + 1} "
                                f"MISSION_COUNT")
        return self._stalled()

    def _resend(self, now) -> list:
        k = self.last_sent
        if self.lookahead and k < self.count - 1:
            # k for a vehicle still waiting for it, k+1.. for one whose request(s) were lost
            ahead = range(k + 1, min(self.count, k + 1 + min(self._consecutive,
                                                             self.s.lookahead_max)))
            self.presented.update(ahead)
            return self._items_out([k, *ahead], now)
        if k < self.count - 1 and self._consecutive >= self.s.fast_resends:
            # Still no request for the next item: more likely that request was lost than
            # our copies.  A vehicle that drops the duplicate and restarts its own re-request
            # timer on every item it receives (MAVSDK: 0.5 s) would never re-request while
            # we keep re-sending quickly, so give it room (its timer plus a reply).
            self.deadline = max(self.deadline, now + self.s.slow_resend_s)
        return self._items_out([k], now)
