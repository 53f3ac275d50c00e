"""Edge losses: cross-entropy, class-balanced CE, and step-wise class-balanced CE (paper eq. 5).

All take logits ``(B, T, C)`` and labels ``(B, T)`` with ``IGNORE`` on padding;
padding never contributes. The class-balanced weight of a class seen ``n``
times is ``(1 - beta) / (1 - beta**n)`` (Cui et al.); a class absent from the
batch gets no weight (no target uses it), instead of the reference's
``1e-8``-guarded division or its crash when the top class is absent.

Step-wise CBCE counts classes per step *within each group of routes of equal
length* (paper eq. 5). Two forms:

``paper``
    ``J = sum_groups sum_routes sum_steps w(t, y) * nll``, the raw weighted sum
    of eq. 5.
``reference``
    what the reference code computes: a weighted *mean* per step,
    summed over steps, each length group scaled by its share of the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from rex.errors import RexError
from rex.model.inputs import IGNORE
from rex.model.loss_config import LossConfig


def class_balanced_weight(counts: torch.Tensor, beta: float) -> torch.Tensor:
    """``(1 - beta) / (1 - beta**n)`` for ``n > 0``; 0 where ``n == 0``."""
    counts = counts.to(torch.float64)
    safe = torch.where(counts > 0, counts, torch.ones_like(counts))
    if beta == 0.0:
        weight = torch.ones_like(counts)
    else:
        weight = (1.0 - beta) / (1.0 - torch.pow(torch.tensor(beta, dtype=torch.float64), safe))
    return torch.where(counts > 0, weight, torch.zeros_like(weight))


def _nll(logits: torch.Tensor, labels: torch.Tensor, smoothing: float = 0.0) -> torch.Tensor:
    """Per-step negative log-likelihood ``(B, T)`` of the (smoothed) target, 0 on padding."""
    valid = labels != IGNORE
    log_p = F.log_softmax(logits.float(), dim=-1)
    picked = -log_p.gather(-1, labels.clamp(min=0).unsqueeze(-1)).squeeze(-1)
    if smoothing > 0.0:  # skipped at 0 so the paper's loss keeps its exact arithmetic
        picked = (1.0 - smoothing) * picked - smoothing * log_p.mean(dim=-1)
    return torch.where(valid, picked, torch.zeros_like(picked))


def edge_loss(logits: torch.Tensor, labels: torch.Tensor, config: LossConfig) -> torch.Tensor:
    """The configured loss of a batch (a scalar).

    Parameters
    ----------
    logits
        ``(B, T, C)`` classifier outputs.
    labels
        ``(B, T)`` intentions, ``IGNORE`` on padded steps.
    config
        Which loss and its parameters.
    """
    valid = labels != IGNORE
    if not bool(valid.any()):
        raise RexError("a batch without a single labelled step has no loss")
    nll = _nll(logits, labels, config.label_smoothing)
    num_classes = logits.shape[-1]
    if config.name == "ce":
        return nll[valid].mean()
    if config.name == "cbce":
        counts = torch.bincount(labels[valid], minlength=num_classes)
        weight = class_balanced_weight(counts, config.beta).to(nll.dtype)
        w = weight[labels[valid]]
        return (w * nll[valid]).sum() / w.sum()
    return _stepwise_cbce(nll, labels, valid, num_classes, config)


@dataclass(frozen=True)
class StepwiseWeights:
    """Eq. 5's weights of a batch: per edge, and the (length group, step) cell of each edge."""

    weight: torch.Tensor  # (B, T), 0 on padding
    count: torch.Tensor  # (B, T), edges of the edge's class in its cell; 0 on padding
    cell: torch.Tensor  # (B, T), group * T + step
    group: torch.Tensor  # (B,), length group of each route
    groups: int


def stepwise_weights(labels: torch.Tensor, num_classes: int, beta: float) -> StepwiseWeights:
    """The step-wise class-balanced weight of every labelled edge of a batch (paper eq. 5).

    Parameters
    ----------
    labels
        ``(B, T)`` intentions, ``IGNORE`` on padded steps.
    num_classes
        Number of intentions of the problem.
    beta
        Class-balancing parameter in [0, 1).

    Returns
    -------
    StepwiseWeights
        An edge's weight is ``(1 - beta) / (1 - beta**n)``, ``n`` the number of edges
        of its class at its step among the routes of its length in the batch.
    """
    valid = labels != IGNORE
    b, t = labels.shape
    lengths = valid.sum(dim=1)
    _, group = torch.unique(lengths, return_inverse=True)  # (B,) length group of each route
    steps = torch.arange(t, device=labels.device).expand(b, t)
    cell = group[:, None] * t + steps
    classed = cell * num_classes + labels.clamp(min=0)
    groups = int(group.max()) + 1
    counts = torch.zeros(groups * t * num_classes, dtype=torch.long, device=labels.device)
    counts.scatter_add_(0, classed[valid], torch.ones_like(classed[valid]))
    weight = class_balanced_weight(counts, beta)[classed]
    weight = torch.where(valid, weight, torch.zeros_like(weight))
    count = torch.where(valid, counts[classed], torch.zeros_like(classed))
    return StepwiseWeights(weight, count, cell, group, groups)


def _stepwise_cbce(nll, labels, valid, num_classes, config: LossConfig) -> torch.Tensor:
    b, t = labels.shape
    weights = stepwise_weights(labels, num_classes, config.beta)
    w = weights.weight.to(nll.dtype)
    if config.scbce_form == "paper":
        return (w * nll).sum()
    # reference: weighted mean per (group, step), summed over steps, scaled by B_g / B
    per_cell = weights.cell[valid]
    numerator = torch.zeros(weights.groups * t, dtype=nll.dtype, device=nll.device)
    denominator = torch.zeros_like(numerator)
    numerator.scatter_add_(0, per_cell, (w * nll)[valid])
    denominator.scatter_add_(0, per_cell, w[valid])
    step_means = torch.where(denominator > 0, numerator / denominator.clamp(min=1e-30), 0.0)
    share = torch.bincount(weights.group, minlength=weights.groups).to(nll.dtype) / b
    return (step_means.view(weights.groups, t).sum(dim=1) * share).sum()
