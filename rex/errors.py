"""Exceptions shared by the whole library.

Every error says which value was wrong and what was expected, so that a
command-line user sees one useful line instead of a traceback.
"""


class RexError(Exception):
    """Base class of every error rex raises on purpose."""


class InstanceError(RexError, ValueError):
    """An instance's arrays have the wrong shape, range or type."""


class RouteError(RexError, ValueError):
    """A route or prefix is malformed or breaks a rule before any solving."""


class SolveError(RexError):
    """A solver could not return a feasible solution that honours the prefix."""


class NotProvenError(SolveError):
    """An exact solver ran out of time before proving its answer: no proof of anything.

    Unlike the exact solvers' other ``SolveError`` (no completion exists, proven), it
    says nothing about the instance, so nobody may read it as infeasibility.
    """


class UnsupportedError(RexError, ValueError):
    """A solver was asked for a problem, prefix or option it does not serve."""


def check_choice(value, choices, name: str, error: type[RexError] = RexError):
    """Return ``value`` when it is one of ``choices``; otherwise raise ``error`` naming both.

    The one rule for every "pick one of these" setting, so that every such error reads
    the same: ``<name> <value>: expected one of [<choices>]``. A ``name`` ending in ``=``
    (a ``key=`` as the user typed it in an override) is joined to the value without a space.

    Parameters
    ----------
    value
        What the user gave; an unhashable value is simply not a choice.
    choices
        The accepted values (a sequence or mapping keeps its order; a set is sorted).
    name
        What the value is, as the user knows it (``"trainer.precision"``, ``"unknown solver"``).
    error
        The :class:`RexError` subclass to raise.

    Raises
    ------
    RexError
        ``error`` when ``value`` is not one of ``choices``.
    """
    try:
        if value in choices:
            return value
    except TypeError:  # unhashable (a list from a JSON file): not a choice either
        pass
    listing = sorted(choices) if isinstance(choices, set | frozenset) else list(choices)
    separator = "" if name.endswith("=") else " "
    raise error(f"{name}{separator}{value!r}: expected one of {listing}")
