"""How rex writes a job's wall time: hours from one hour, minutes from one minute, else seconds."""

from __future__ import annotations


def wall_time(seconds: float) -> str:
    """``seconds`` as ``"2.6 h"``, ``"32 min"`` or ``"45 s"`` (cards, tables, status lines).

    One rule everywhere, so a dataset's card, its table and the experiment's status line
    give one job's time in the same words; a job under an hour reads in minutes, never as
    ``"0.0 h"``.
    """
    # the unit is chosen on the rounded figure, so 3599 s reads "1.0 h", not "60 min"
    if round(seconds / 60) >= 60:
        return f"{seconds / 3600:.1f} h"
    if round(seconds) >= 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds:.0f} s"
