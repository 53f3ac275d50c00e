"""What an annotation gives: every edge's label, and the class shares per step."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rex.errors import RexError


class AnnotationError(RexError):
    """A compared problem could not be solved; names instance, vehicle, step and reason."""


@dataclass(frozen=True)
class EdgeLabels:
    """The intention of every edge of a solution.

    Attributes
    ----------
    problem : str
        The annotated problem.
    class_names : tuple of str
        Names of the label values, in order.
    labels : tuple of tuple of int
        One tuple per vehicle route, label of step ``t`` at index ``t - 1``.
    annotator, strategy : str
        How the labels were made.
    solves : int
        Compared-problem solves that ran (the fast path's saving shows here).
    seconds : float
        Wall-clock time of the annotation.
    """

    problem: str
    class_names: tuple[str, ...]
    labels: tuple[tuple[int, ...], ...]
    annotator: str
    strategy: str
    solves: int = 0
    seconds: float = 0.0

    def named(self) -> list[list[str]]:
        """The labels as class names."""
        return [[self.class_names[y] for y in route] for route in self.labels]


def class_ratio_per_step(label_sequences: Sequence[Sequence[int]], num_classes: int) -> np.ndarray:
    """Share of each class at each step over many labelled routes, shape ``(max_steps, C)``.

    Row ``t - 1`` averages the routes that have a step ``t`` (the paper's Fig. 3).
    """
    longest = max((len(s) for s in label_sequences), default=0)
    counts = np.zeros((longest, num_classes))
    for sequence in label_sequences:
        for t, label in enumerate(sequence):
            counts[t, label] += 1
    totals = counts.sum(axis=1, keepdims=True)
    return np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
