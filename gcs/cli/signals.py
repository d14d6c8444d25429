"""Stop signals for the commands that run until Ctrl-C (``gcs sitl``, ``gcs view``)."""
from __future__ import annotations

import contextlib
import signal
import threading


@contextlib.contextmanager
def interrupt_on_stop_signals():
    """SIGINT and SIGTERM raise KeyboardInterrupt while inside, whatever was inherited: a shell
    starts background jobs with SIGINT ignored, and a supervisor stops with SIGTERM; either way
    what the command started (SITL children in their own sessions, a page's server) must be
    stopped, not orphaned.  Yields ``shield()``, which ignores both from then on (while
    stopping).  Outside the main thread: no change."""
    names = (signal.SIGINT, signal.SIGTERM)
    if threading.current_thread() is not threading.main_thread():
        yield lambda: None
        return

    def interrupt(*_):
        raise KeyboardInterrupt

    old = {s: signal.signal(s, interrupt) for s in names}
    try:
        yield lambda: [signal.signal(s, signal.SIG_IGN) for s in names]
    finally:
        for s, h in old.items():
            signal.signal(s, h)
