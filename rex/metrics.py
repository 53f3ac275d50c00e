"""Label-agreement metrics (accuracy, per-class and macro F1) on flat label arrays."""

from __future__ import annotations

import numpy as np


def per_class_f1(truth, predicted, num_classes: int) -> np.ndarray:
    """F1 of each class; a class absent from both truth and prediction scores NaN."""
    truth, predicted = np.asarray(truth), np.asarray(predicted)
    if truth.shape != predicted.shape:
        raise ValueError(f"truth {truth.shape} and predicted {predicted.shape} differ in shape")
    scores = np.full(num_classes, np.nan)
    for c in range(num_classes):
        tp = np.sum((truth == c) & (predicted == c))
        denominator = np.sum(truth == c) + np.sum(predicted == c)
        if denominator:
            scores[c] = 2 * tp / denominator
    return scores


def macro_f1(truth, predicted, num_classes: int) -> float:
    """Mean F1 over the classes present in truth or prediction."""
    return float(np.nanmean(per_class_f1(truth, predicted, num_classes)))


def accuracy(truth, predicted) -> float:
    """Share of equal labels."""
    truth, predicted = np.asarray(truth), np.asarray(predicted)
    return float(np.mean(truth == predicted)) if truth.size else float("nan")
