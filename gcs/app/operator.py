"""The operator in control: fleet commands (return to launch, land, loiter, resume, arm, disarm,
a mode by name) and the fleet's status, over one session (one socket per --connect), each
confirmed by the vehicles (:mod:`gcs.link.fleet_command`).  What a ``gcs rtl`` / ``gcs status``
calls; loads neither the planner nor matplotlib."""
from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

from ..link.dispatcher import Dispatcher
from ..link.fleet_command import ACTIONS, Action, FleetCommand, FleetStatus, Outcome
from ..link.session import open_session
from ..link.vehicle_state import VehicleState
from .vehicles import check_url

__all__ = ["FleetResult", "command_fleet", "fleet_status", "status_session", "ACTIONS", "Action", "no_vehicle_hint"]

COMMAND_BOUND_S = 30.0  # s after the listening for the commands' ACKs and HEARTBEATs (theirs: ~5 s)


@dataclass
class FleetResult:
    """Each vehicle's outcome and last state; ``now``: the session's clock at the end."""

    outcomes: dict[int, Outcome]
    states: dict[int, VehicleState]
    now: float
    heard_elsewhere: list[int] = field(default_factory=list)  # sysids heard but not asked for

    @property
    def ok(self) -> bool:
        return bool(self.outcomes) and all(o.ok for o in self.outcomes.values())


def _connection(urls: list[str]):
    urls = [check_url(u) for u in urls]
    return urls[0] if len(urls) == 1 else urls


def command_fleet(urls: list[str], action: Action, sysids=None, *, timeout_s: float = 5.0,
                  mode: str | None = None, force: bool = False, signing_key=None, hooks=()) -> FleetResult:
    """``action`` to every vehicle heard on ``urls`` within ``timeout_s`` (or to ``sysids``),
    each confirmed (HEARTBEAT / COMMAND_ACK); one :class:`Outcome` per vehicle."""
    op = FleetCommand(action, sysids, listen_s=timeout_s, mode=mode, force=force)
    with open_session(_connection(urls), None, signing_key=signing_key, hooks=hooks) as ses:
        d = Dispatcher(ses)
        d.add(op)
        d.run(max_seconds=timeout_s + COMMAND_BOUND_S)
        now = ses.clock()
        elsewhere = sorted(s for s in ses.heard if sysids is not None and s not in sysids)
    for s, st in op.states.items():
        if s not in op.outcomes:  # the whole bound ran out (a vehicle that kept answering IN_PROGRESS)
            op.outcomes[s] = Outcome(s, "no answer", f"no outcome within {timeout_s + COMMAND_BOUND_S:g} s")
    return FleetResult(dict(sorted(op.outcomes.items())), op.states, now, elsewhere)


def fleet_status(urls: list[str], sysids=None, *, timeout_s: float = 5.0, watch: bool = False,
                 period_s: float = 1.0, on_round=None, signing_key=None, hooks=()) -> FleetResult:
    """The state of every vehicle heard on ``urls`` (or of ``sysids``): once, or with ``watch``
    every ``period_s`` until interrupted, ``on_round(states, now)`` after each."""
    op = FleetStatus(sysids, listen_s=timeout_s, period_s=period_s if watch else 1.5,
                     rounds=math.inf if watch else 1, on_round=on_round)
    with open_session(_connection(urls), None, signing_key=signing_key, hooks=hooks) as ses:
        d = Dispatcher(ses)
        d.add(op)
        d.run(max_seconds=math.inf if watch else timeout_s + 5.0)
        now = ses.clock()
        elsewhere = sorted(s for s in ses.heard if sysids is not None and s not in sysids)
    outcomes = {s: Outcome(s, "ok" if st.heard else "not heard", st.line()) for s, st in op.states.items()}
    return FleetResult(dict(sorted(outcomes.items())), op.states, now, elsewhere)


@contextlib.contextmanager
def status_session(urls: list[str], *, signing_key=None, hooks=()):
    """One session over ``urls`` (one socket each) to watch the fleet on (``gcs status --view``)."""
    with open_session(_connection(urls), None, signing_key=signing_key, hooks=hooks) as ses:
        yield ses


def no_vehicle_hint(urls: list[str], heard_sysids, timeout_s: float) -> str:
    """The "no HEARTBEAT" line: what was heard instead, and the udpin / udpout hint."""
    urls = [check_url(u) for u in urls]
    heard = f"heard sysid(s) {', '.join(map(str, heard_sysids))} instead" if heard_sysids else "heard nothing"
    hints = []
    for u in urls:
        proto, _, rest = u.partition(":")
        if proto == "udpout":
            hints.append(f"{u} sends first: the vehicle must listen there; if it sends to us, use udpin:0.0.0.0:"
                         f"{rest.rpartition(':')[2]}")
        elif proto in ("udpin", "udp"):
            hints.append(f"{u} waits for the vehicle to send to this port; if it listens instead, use "
                         f"udpout:HOST:{rest.rpartition(':')[2]}")
    return (f"no HEARTBEAT within {timeout_s:g} s on {', '.join(urls)} ({heard})"
            + ("; " + "; ".join(hints) if hints else ""))
