"""Classify the edges of many routes fast: graph once per instance, length buckets, inference mode."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from rex.model.classifier import EdgeClassifier
from rex.model.inputs import RouteExample, collate


@dataclass(frozen=True)
class Intentions:
    """Predicted class and class probabilities of every edge of one instance's routes."""

    labels: tuple[np.ndarray, ...]  # per vehicle route (T,)
    probabilities: tuple[np.ndarray, ...]  # per vehicle route (T, C)


def classify(
    model: EdgeClassifier,
    examples: Sequence[RouteExample],
    *,
    batch_size: int = 512,
    bucket: bool = True,
    dtype: torch.dtype | None = None,
) -> list[Intentions]:
    """Intentions of every route of every example, in the order given.

    Parameters
    ----------
    model
        A trained classifier (put in eval mode here).
    examples
        Inputs from :func:`rex.model.examples_from_routes`.
    batch_size
        Instances per forward pass.
    bucket
        Batch instances of similar route length together (less padding).
    dtype
        Autocast to this dtype (e.g. ``torch.bfloat16``) on CPU; ``None`` keeps fp32.
    """
    model.eval()
    order = list(range(len(examples)))
    if bucket:
        order.sort(key=lambda i: max(len(t) for t in examples[i].tails))
    out: list[Intentions | None] = [None] * len(examples)
    with torch.inference_mode(), torch.autocast("cpu", dtype=dtype, enabled=dtype is not None):
        for start in range(0, len(order), batch_size):
            chosen = order[start : start + batch_size]
            batch = collate([examples[i] for i in chosen])
            probabilities = torch.softmax(model(batch).float(), dim=-1).numpy()
            row = 0
            for i in chosen:
                labels, probs = [], []
                for tails in examples[i].tails:
                    for p in examples[i].split(probabilities[row, : len(tails)]):
                        probs.append(p)
                        labels.append(p.argmax(axis=-1))
                    row += 1
                out[i] = Intentions(tuple(labels), tuple(probs))
    return out
