"""run_job: every way a job ends is one line and an exit status."""

from __future__ import annotations

import pytest

from rex.errors import RexError
from rex.stopping import EXIT_CTRL_C, EXIT_SIGTERM, Stopped, run_job


def _raises(exc_factory):
    def work():
        raise exc_factory()

    return work


def _import_failed_by(signal_exception):
    """An ImportError raised out of a signal that landed inside a module's initialisation."""

    def work():
        try:
            raise signal_exception
        except BaseException as inner:
            raise ImportError("initialization failed") from inner

    return work


def test_an_error_caused_by_sigterm_is_the_stop(capsys):
    """SIGTERM inside a C extension's import comes back as ImportError: still 143, one line."""
    assert run_job("job", _import_failed_by(Stopped())) == EXIT_SIGTERM
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["job: stopped by SIGTERM; rerun the same command to resume"]


def test_an_error_raised_while_handling_ctrl_c_is_the_interrupt(capsys):
    """An error whose context is a KeyboardInterrupt ends as Ctrl-C does: 130."""

    def work():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise OSError("database is locked")  # noqa: B904  (the context is the point)

    assert run_job("job", work) == EXIT_CTRL_C
    assert capsys.readouterr().err.startswith("job: interrupted (Ctrl-C)")


def test_user_errors_are_one_line_and_exit_2(capsys):
    """A RexError is the user's to fix: exit 2 with its message."""
    assert run_job("job", _raises(lambda: RexError("bad value 3"))) == 2
    assert capsys.readouterr().err.strip() == "job: error: bad value 3"


def test_a_declared_exit_code_is_kept(capsys):
    """An exception given its own status ends with it."""

    class Busy(Exception):
        pass

    assert run_job("job", _raises(lambda: Busy("held")), exit_codes={Busy: 3}) == 3
    assert capsys.readouterr().err.strip() == "job: held"


def test_a_bug_is_not_hidden():
    """Any other error propagates with its traceback."""
    with pytest.raises(ZeroDivisionError):
        run_job("job", _raises(ZeroDivisionError))


def test_signal_behind_finds_the_stop_under_a_library_error_and_nothing_under_a_bug():
    """An error raised while handling SIGTERM is the stop's; one with no signal behind is not."""
    from rex.stopping import signal_behind

    try:
        try:
            raise Stopped()
        except Stopped as stop:
            raise OSError("the library's own error") from stop
    except OSError as exc:
        assert signal_behind(exc) is Stopped
    try:
        try:
            raise Stopped()
        except Stopped:
            raise OSError("raised while handling it") from None  # its context is still kept
    except OSError as exc:
        assert signal_behind(exc) is Stopped
    assert signal_behind(ValueError("a bug")) is None


def _sigterm_self():
    import os
    import signal

    os.kill(os.getpid(), signal.SIGTERM)


def test_within_sigterm_noted_the_signal_waits_for_the_safe_point_then_still_stops():
    """SIGTERM inside sigterm_noted lets the running step finish; unacted on, the block's end
    raises Stopped, and the raising handler is back after it."""
    from rex.stopping import SigtermNote, sigterm_noted, sigterm_raises

    finished = []
    with sigterm_raises():
        with pytest.raises(Stopped):
            with sigterm_noted(SigtermNote()) as note:
                _sigterm_self()
                finished.append("the step after the signal")
        assert finished == ["the step after the signal"] and note.received
        with pytest.raises(Stopped):
            _sigterm_self()  # raise-anywhere again outside the block


def test_a_noted_sigterm_acted_on_raises_nothing_more():
    """Once the holder of the note has stopped for it (and cleared it), the block adds nothing."""
    from rex.stopping import SigtermNote, sigterm_noted, sigterm_raises

    with sigterm_raises():
        with sigterm_noted(SigtermNote()) as note:
            _sigterm_self()
            acted_on, note.received = note.received, False
    assert acted_on


def test_sigterm_noted_leaves_a_handler_it_did_not_install_alone():
    """Outside sigterm_raises (a host's own SIGTERM handling) it changes no handler."""
    import signal

    from rex.stopping import SigtermNote, sigterm_noted

    def hosts_handler(signum, frame):
        pass

    previous = signal.signal(signal.SIGTERM, hosts_handler)
    try:
        with sigterm_noted(SigtermNote()):
            assert signal.getsignal(signal.SIGTERM) is hosts_handler
    finally:
        signal.signal(signal.SIGTERM, previous)
