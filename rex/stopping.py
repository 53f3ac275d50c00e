"""SIGTERM as an exception, so a command stops the way Ctrl-C stops it: cleanly, in one line.

Python ends a process on SIGTERM without running a ``finally``: a lock stays
taken, a temporary file stays behind, the user reads nothing. Within
:func:`sigterm_raises`, SIGTERM raises :class:`Stopped` in the main thread
instead; every command catches it, prints one line and exits 143 (what a shell
reports for a process ended by SIGTERM). Work with safe points of its own (a training's
batch ends) defers that stop to them within :func:`sigterm_noted`.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from rex.errors import RexError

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


@dataclass
class SigtermNote:
    """Whether SIGTERM arrived within :func:`sigterm_noted`; the code that holds it stops at
    its next safe point."""

    received: bool = False

    def _note(self, signum, frame) -> None:
        self.received = True


@contextlib.contextmanager
def sigterm_noted(note: SigtermNote) -> Iterator[SigtermNote]:
    """Within :func:`sigterm_raises`, defer its stop: in the block SIGTERM only sets
    ``note.received``; after it the raising handler comes back, and a SIGTERM noted but not
    acted on raises :class:`Stopped` there.

    For work that has safe points of its own (a training's batch ends): a signal raised
    anywhere lands inside whatever library runs at that instant (a tracking store's SQL
    fetch, say), which then logs its own traceback and may keep a lock. Where SIGTERM does
    not raise (outside the main thread, or where a host such as a Ray worker handles it) it
    changes nothing.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not _raise_stopped
    ):
        yield note
        return
    previous = signal.signal(signal.SIGTERM, note._note)
    try:
        yield note
    finally:
        signal.signal(signal.SIGTERM, previous)
    if note.received:  # it came after the last safe point: the stop is not lost
        raise Stopped


class Interrupted(Exception):
    """Work stopped by a signal that the same command resumes; ``exit_code`` as a shell
    reports that signal (143 SIGTERM, 130 Ctrl-C)."""

    def __init__(self, message: str, exit_code: int = EXIT_SIGTERM) -> None:
        super().__init__(message)
        self.exit_code = exit_code


def run_job(
    name: str,
    work: Callable[[], int],
    *,
    on_stop: str | Callable[[], str] = "rerun the same command to resume",
    errors: tuple[type[BaseException], ...] = (RexError,),
    exit_codes: Mapping[type[BaseException], int] | None = None,
) -> int:
    """Run a job's ``work()`` and turn every way it ends into one line and an exit status.

    Parameters
    ----------
    name
        The job's name, the first word of each line (``"train: error: ..."``).
    work
        The job; returns its exit status.
    on_stop
        What a stop by Ctrl-C (130) or SIGTERM (143) adds after the reason: what was kept
        and how to go on; or a function giving that text when the stop comes.
    errors
        Exceptions that are the user's to fix: one line, exit 2.
    exit_codes
        Further exceptions with their own status (a busy lock, say), said as they are.
    """
    hint = on_stop if callable(on_stop) else (lambda: on_stop)
    try:
        with sigterm_raises():
            return work()
    except Interrupted as exc:
        print(f"{name}: stopped: {exc}", file=sys.stderr)
        return exc.exit_code
    except (KeyboardInterrupt, Stopped, Exception) as exc:
        # the stop itself, or an error it caused: a signal that lands inside a C extension's
        # import or a library's handler comes back as that code's own error (ImportError
        # "initialization failed"), and the stop behind it is what ended the job
        if (code := say_stop(name, exc, hint())) is not None:
            return code
        if isinstance(exc, errors):
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2
        for kind, code in (exit_codes or {}).items():
            if isinstance(exc, kind):
                print(f"{name}: {exc}", file=sys.stderr)
                return code
        raise


def say_stop(name: str, exc: BaseException, hint: str = "") -> int | None:
    """When a stop is behind ``exc`` (:func:`signal_behind`): print its one line (``name``,
    the signal, then ``hint``) and give its exit status (143 or 130); else None."""
    behind = signal_behind(exc)
    if behind is None:
        return None
    said = "stopped by SIGTERM" if behind is Stopped else "interrupted (Ctrl-C)"
    print(f"{name}: {said}" + (f"; {hint}" if hint else ""), file=sys.stderr)
    return EXIT_SIGTERM if behind is Stopped else EXIT_CTRL_C


def signal_behind(exc: BaseException) -> type[BaseException] | None:
    """``Stopped`` or ``KeyboardInterrupt`` when ``exc`` is one or one caused it (at any depth):
    a library that catches the stop and raises its own error still ended by the signal."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, Stopped | KeyboardInterrupt):
            return Stopped if isinstance(exc, Stopped) else KeyboardInterrupt
        exc = exc.__cause__ or exc.__context__
    return None
