"""Coordinates as the classifier reads them: in the unit square it was trained on.

Every generated instance lies in the unit square, and so did every route a classifier was
trained on; an instance from elsewhere (a VRPLIB file with coordinates up to 1,000, a tour
in longitude and latitude) would put its node features far outside anything the classifier
has seen, and it then answers one class with full confidence. Such coordinates are moved
and scaled, by one factor for both axes so that shapes and relative distances hold, into
the unit square, as neural routing models are usually evaluated on files of other scales.
Coordinates already inside it are read unchanged, so the classifier's training features,
and every shipped classifier's figures, do not move.
"""

from __future__ import annotations

import numpy as np


def in_unit_square(coords: np.ndarray) -> bool:
    """Whether every coordinate lies in [0, 1] (what the classifier reads unchanged)."""
    return bool(coords.size == 0 or (coords.min() >= 0.0 and coords.max() <= 1.0))


def unit_square_extent(coords: np.ndarray) -> float:
    """What :func:`unit_square` divides by: 1.0 inside the unit square, else the larger extent
    (x or y) of ``coords`` (1.0 when every node stands at one point).

    Travel costs shrink by the same factor, so values in their units (PCTSP's penalties) are
    read divided by it too.
    """
    if in_unit_square(coords):
        return 1.0
    extent = float((coords.max(axis=0) - coords.min(axis=0)).max())
    return extent if extent > 0.0 else 1.0


def unit_square(coords: np.ndarray) -> np.ndarray:
    """``coords`` unchanged inside the unit square, else moved to the origin and divided by
    their larger extent (x or y), so they span [0, 1] on that axis."""
    if in_unit_square(coords):
        return coords
    # every node at one point: the extent reads 1.0, so they all read as the origin
    return (coords - coords.min(axis=0)) / unit_square_extent(coords)


def in_other_frame(
    instance,
    factor: float,
    shift: tuple[float, float] = (0.0, 0.0),
    *,
    prize_factor: float = 1.0,
):
    """``instance`` in another frame: coordinates ``coords * factor + shift``; time windows
    and penalties times ``factor`` (travel times and costs, from the coordinates, scale with
    them); prizes and ``min_prize`` times ``prize_factor``; every other field as it was. The
    same problem, its routes and labels the same: what a file of another scale holds.

    Raises
    ------
    ValueError
        When ``instance`` has no coordinates (a travel-time matrix has no frame to move).
    """
    import dataclasses

    if instance.coords is None:
        raise ValueError("an instance without coordinates has no frame to move")
    changes = {"coords": instance.coords * factor + np.asarray(shift, dtype=float)}
    if getattr(instance, "windows", None) is not None:
        changes["windows"] = instance.windows * factor
    if getattr(instance, "has_prizes", False):
        changes["penalties"] = instance.penalties * factor
        changes["prizes"] = instance.prizes * prize_factor
        changes["min_prize"] = instance.min_prize * prize_factor
    fields = {f.name for f in dataclasses.fields(instance) if f.init}
    kept = {name: getattr(instance, name) for name in fields if name not in changes}
    kept.pop("travel_time", None)  # recomputed from the moved coordinates
    return type(instance)(**kept, **changes)
