"""The error of the flight code, in a module of its own so the command line can catch it without
loading the flight code (and pymavlink's mavutil) for commands that never fly."""
from __future__ import annotations

__all__ = ["ControlError"]


class ControlError(RuntimeError):
    """A vehicle that cannot be flown (no heartbeat, a command denied or unanswered)."""

    def __init__(self, message: str, sysid: int | None = None, unreachable: bool = False):
        super().__init__(message)
        self.sysid = sysid
        self.unreachable = unreachable
