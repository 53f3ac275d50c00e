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
