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


class UnsupportedError(RexError, ValueError):
    """A solver was asked for a problem, prefix or option it does not serve."""
