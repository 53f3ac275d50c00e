"""Checked conversion of instance data, and what a broken rule looks like.

Shared by the instance base class and the timing helpers, so neither imports the other
for them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rex.errors import InstanceError

# Float sums taken in a different order differ by ~1e-16 relative; 1e-9 keeps
# "arrival == close" and "prize == min_prize" feasible without admitting any
# violation a solver could exploit (solvers work on integers scaled by 1e6).
FEASIBILITY_TOLERANCE = 1e-9


def as_array(
    name: str,
    value: Any,
    *,
    shape: tuple[int | None, ...],
    dtype: type = np.float64,
    minimum: float | None = None,
) -> np.ndarray:
    """Convert ``value`` to a read-only array, checking shape, NaN and range.

    ``None`` in ``shape`` accepts any length on that axis.
    """
    try:
        array = np.array(value, dtype=dtype, copy=True)
    except (TypeError, ValueError) as exc:
        shown = " ".join(repr(value).split())  # numpy's repr spans lines; an error is one
        raise InstanceError(f"{name} must be numeric, got {shown:.80}") from exc
    except OverflowError as exc:  # a number past the type's range (2**63 for integers)
        shown = " ".join(repr(value).split())
        kind = "a 64-bit integer" if dtype is np.int64 else "a 64-bit float"
        raise InstanceError(f"{name} must fit {kind}, got {shown:.80}") from exc
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        want_text = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
        raise InstanceError(f"{name} must have shape {want_text}, got {array.shape}")
    if np.issubdtype(array.dtype, np.floating) and not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InstanceError(f"{name} has a non-finite value at index {tuple(bad.tolist())}")
    if minimum is not None and array.size and array.min() < minimum:
        bad = np.unravel_index(np.argmin(array), array.shape)
        raise InstanceError(
            f"{name} must be >= {minimum}, got {array[bad]:g} at index {tuple(int(i) for i in bad)}"
        )
    if dtype is np.int64 and value is not None:
        original = np.asarray(value)
        if np.issubdtype(original.dtype, np.floating) and not np.array_equal(original, array):
            shown = " ".join(repr(original.ravel()[:5].tolist()).split())
            raise InstanceError(f"{name} must hold integers, got {shown}...")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Violation:
    """The first constraint a route breaks, named and located."""

    constraint: str  # "time_window", "capacity", "min_prize", "coverage"
    message: str
    vehicle: int | None = None
    position: int | None = None
    node: int | None = None
