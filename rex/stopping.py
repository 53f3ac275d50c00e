"""SIGTERM as an exception, so a command stops the way Ctrl-C stops it: cleanly, in one line.

Python ends a process on SIGTERM without running a ``finally``: a lock stays
taken, a temporary file stays behind, the user reads nothing. Within
:func:`sigterm_raises`, SIGTERM raises :class:`Stopped` in the main thread
instead; every command catches it, prints one line and exits 143 (what a shell
reports for a process ended by SIGTERM).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

EXIT_SIGTERM = 143
EXIT_CTRL_C = 130


class Stopped(BaseException):
    """SIGTERM arrived (a BaseException, like KeyboardInterrupt: ``except Exception`` lets it by)."""


def _raise_stopped(signum, frame) -> None:
    raise Stopped


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Stopped`; the earlier handler comes back after.

    Outside the main thread (where Python allows no signal handler) it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_stopped)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
