"""Training-time augmentation by the symmetries of the unit square.

Every problem's node features start with the coordinates ``x, y``. On a
Euclidean instance in the unit square, the eight maps of the square onto
itself (rotations by 90 degrees and reflections, the dihedral group D4) keep
every distance, so the optimal routes and every edge label stay what they
were; only the coordinate inputs change. Training on a random one of the
eight per instance shows the classifier eight times as many distinct inputs
with the same labels (the trick of POMO's instance augmentation).
"""

from __future__ import annotations

import torch

from rex.errors import RexError
from rex.model.inputs import RouteBatch

NUM_SYMMETRIES = 8


def dihedral_coordinates(coords: torch.Tensor, which: torch.Tensor) -> torch.Tensor:
    """``coords`` ``(G, n, 2)`` mapped by symmetry ``which[g]`` in ``0..7`` of the unit square.

    Bit 0 swaps x and y, bit 1 reflects x (``1 - x``), bit 2 reflects y; the
    eight combinations are the eight symmetries, 0 the identity.
    """
    if coords.shape[-1] != 2 or coords.shape[0] != which.shape[0]:
        raise RexError(
            f"expected coords (G, n, 2) and one symmetry per graph, got {tuple(coords.shape)} "
            f"and {tuple(which.shape)}"
        )
    flag = lambda bit: ((which >> bit) & 1).bool()[:, None]  # noqa: E731  (G, 1)
    x, y = coords[..., 0], coords[..., 1]
    x, y = torch.where(flag(0), y, x), torch.where(flag(0), x, y)
    x = torch.where(flag(1), 1.0 - x, x)
    y = torch.where(flag(2), 1.0 - y, y)
    return torch.stack((x, y), dim=-1)


def augment_dihedral(batch: RouteBatch, generator: torch.Generator) -> RouteBatch:
    """The batch with each graph's coordinates moved by a random symmetry of the unit square.

    Raises
    ------
    RexError
        When a real node lies outside the unit square (the symmetries would move
        it out of the data's range), naming the coordinate found.
    """
    graphs = batch.graphs
    real = graphs[..., :2][batch.node_mask]
    if real.numel() and (real.min() < 0 or real.max() > 1):
        raise RexError(
            "data.augment=dihedral needs coordinates in the unit square [0, 1]^2; this batch "
            f"has a node at {float(real.min()):.4g} .. {float(real.max()):.4g} "
            "(use data.augment=none)"
        )
    which = torch.randint(NUM_SYMMETRIES, (graphs.shape[0],), generator=generator)
    moved = graphs.clone()
    moved[..., :2] = dihedral_coordinates(graphs[..., :2], which.to(graphs.device))
    # padding nodes stay zero, as collate made them
    moved[~batch.node_mask] = 0.0
    fields = {f: getattr(batch, f) for f in batch.__dataclass_fields__}
    return RouteBatch(**{**fields, "graphs": moved})
