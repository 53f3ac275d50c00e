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


def f1_per_step(truth_sequences, predicted_sequences, num_classes: int) -> np.ndarray:
    """Macro-F1 at each step over every route long enough to have it (NaN past the longest)."""
    truth_sequences, predicted_sequences = _paired(truth_sequences, predicted_sequences)
    steps = max((len(s) for s in truth_sequences), default=0)
    scores = np.full(steps, np.nan)
    for t in range(steps):
        truth = [s[t] for s in truth_sequences if len(s) > t]
        predicted = [
            p[t] for s, p in zip(truth_sequences, predicted_sequences, strict=True) if len(s) > t
        ]
        scores[t] = macro_f1(truth, predicted, num_classes)
    return scores


def sequential_confusion(
    truth_sequences, predicted_sequences, num_classes: int, length: int | None = None
) -> np.ndarray:
    """Confusion counts per step, ``(T, C, C)``: rows are truth, columns prediction.

    Only routes of exactly ``length`` edges count (default: the most common
    length), so every step compares like with like (the paper's Fig. 6).
    """
    truth_sequences, predicted_sequences = _paired(truth_sequences, predicted_sequences)
    if not truth_sequences:
        return np.zeros((0, num_classes, num_classes), dtype=np.int64)
    if length is None:
        length = modal_length(truth_sequences)
    matrix = np.zeros((length, num_classes, num_classes), dtype=np.int64)
    for truth, predicted in zip(truth_sequences, predicted_sequences, strict=True):
        if len(truth) == length:
            np.add.at(matrix, (np.arange(length), truth, predicted), 1)
    return matrix


def modal_length(sequences) -> int:
    """The most common sequence length (the shortest among ties)."""
    lengths = np.bincount([len(s) for s in sequences])
    return int(np.argmax(lengths))


def _paired(truth_sequences, predicted_sequences):
    truth = [np.asarray(s, dtype=np.int64) for s in truth_sequences]
    predicted = [np.asarray(s, dtype=np.int64) for s in predicted_sequences]
    if len(truth) != len(predicted):
        raise ValueError(f"{len(truth)} truth sequences but {len(predicted)} predicted")
    for i, (a, b) in enumerate(zip(truth, predicted, strict=True)):
        if a.shape != b.shape:
            raise ValueError(f"sequence {i}: truth has {a.size} steps, prediction {b.size}")
    return truth, predicted
