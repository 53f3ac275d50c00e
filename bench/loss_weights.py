"""Where the step-wise class-balanced loss (paper eq. 5) puts its weight, per dataset.

For training batches of 256 routes as ``jobs/train.py`` makes them (CVRP
vehicles joined into one sequence per instance), it prints the batch's length
groups and sequence length, and two figures of the per-edge weights
(:func:`rex.model.losses.stepwise_weights`), each against the class-balanced
CE's (one weight per class over the whole batch, the EC_cbce row) on the same
batches:

- the *effective sample fraction*, Kish's ``(sum w)^2 / sum w^2`` over the
  number of labelled edges: 100 % when every edge weighs the same, and the
  share of the batch a gradient of that variance is worth; also for the
  reference code's form of the loss (``loss.scbce_form=reference``: an edge
  weighs its weight over its step's total, times its length group's share);
- the share of the weight on edges whose (length group, step, class) cell holds
  at most 5 edges, where a weight rests on a handful of routes.

Usage: ``python bench/loss_weights.py DATA_SPLIT [DATA_SPLIT ...] [--routes 2048] [--beta 0.99]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

# bench/dataset_cost.py would shadow the pipeline package
import torch

from pipeline.training.data import RouteShards, first_sample, sample_problem
from rex.errors import RexError
from rex.model import ClassifierConfig
from rex.model.inputs import IGNORE, collate
from rex.model.losses import class_balanced_weight, stepwise_weights

BATCH = 256
SMALL_CELL = 5


@dataclass
class BatchFigures:
    """The figures of one batch."""

    groups: int
    steps: int
    effective: float  # eq. 5 weights, fraction of labelled edges
    effective_reference: float  # the reference code's form of them (per-step mean x group share)
    effective_cbce: float
    small_cell_share: float


def effective_fraction(weight: torch.Tensor) -> float:
    """Kish's effective sample size of ``weight`` (1-D, positive) over its length."""
    return float(weight.sum() ** 2 / (weight**2).sum()) / weight.numel()


def batch_figures(labels: torch.Tensor, num_classes: int, beta: float) -> BatchFigures:
    """The figures of one batch of labels ``(B, T)``."""
    valid = labels != IGNORE
    weights = stepwise_weights(labels, num_classes, beta)
    w = weights.weight[valid].double()
    counts = weights.count[valid]
    cells = weights.cell[valid]
    cell_sums = torch.zeros(int(cells.max()) + 1, dtype=w.dtype).index_add_(0, cells, w)
    share = torch.bincount(weights.group).double() / labels.shape[0]
    reference = w / cell_sums[cells] * share[weights.group[:, None].expand_as(labels)[valid]]
    per_class = class_balanced_weight(torch.bincount(labels[valid], minlength=num_classes), beta)
    return BatchFigures(
        groups=weights.groups,
        steps=labels.shape[1],
        effective=effective_fraction(w),
        effective_reference=effective_fraction(reference),
        effective_cbce=effective_fraction(per_class[labels[valid]]),
        small_cell_share=float(w[counts <= SMALL_CELL].sum() / w.sum()),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("splits", nargs="+", help="a dataset split directory (DATA/train)")
    parser.add_argument("--routes", type=int, default=2048)
    parser.add_argument("--beta", type=float, default=0.99)
    args = parser.parse_args()
    if args.routes < BATCH:
        parser.error(f"--routes {args.routes}: expected at least {BATCH} (one batch)")
    print(
        f"eq. 5 weights (beta {args.beta}) over batches of {BATCH} shuffled training routes, "
        f"up to {args.routes} per split"
    )
    for split in args.splits:
        try:
            examples = list(RouteShards(split, shuffle=True, limit=args.routes, cache={}, seed=0))
            problem, customers = sample_problem(first_sample(split))
        except RexError as exc:
            sys.exit(str(exc))  # it names the split
        batches = [
            collate(examples[i : i + BATCH]) for i in range(0, len(examples) - BATCH + 1, BATCH)
        ]
        if not batches:
            sys.exit(f"{split}: {len(examples)} routes, fewer than one batch of {BATCH}")
        classes = ClassifierConfig(problem=problem).num_classes
        figures = [batch_figures(b.labels, classes, args.beta) for b in batches]

        def mean(name: str, figures=figures) -> float:
            return statistics.mean(getattr(f, name) for f in figures)

        print(
            f"  {problem}-{customers} ({Path(split).parent.name}) {len(batches)} batches  "
            f"length groups {mean('groups'):4.1f}  steps {mean('steps'):3.0f}  "
            f"effective edges {100 * mean('effective'):3.0f} % (reference form "
            f"{100 * mean('effective_reference'):3.0f} %, cbce {100 * mean('effective_cbce'):3.0f} %)  "
            f"weight in cells of <= {SMALL_CELL} edges {100 * mean('small_cell_share'):3.0f} %"
        )


if __name__ == "__main__":
    main()
