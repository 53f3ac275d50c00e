"""Figures of classifier results: the sequential confusion matrix (paper Fig. 6), learning curves."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    """matplotlib's pyplot on the Agg backend: figures are files, never windows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _epoch_axes(ax, title: str, legend_size: int) -> None:
    """Labels, title, grid and legend of a macro-F1-per-epoch plot."""
    ax.set_xlabel("epoch")
    ax.set_ylabel("macro-F1 (%)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)


def _save(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (PNG or SVG by suffix) and free it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sequential_confusion(
    matrix: np.ndarray, class_names: tuple[str, ...], path: str | Path
) -> Path:
    """Row-normalised confusion per step, one column of cells per step; PNG or SVG by suffix.

    Parameters
    ----------
    matrix
        ``(T, C, C)`` counts from :func:`rex.metrics.sequential_confusion`.
    class_names
        Names of the C classes (truth rows, prediction columns).
    path
        Output file.
    """
    plt = _pyplot()
    steps, c, _ = matrix.shape
    totals = matrix.sum(axis=2, keepdims=True)
    shares = np.divide(matrix, totals, out=np.zeros(matrix.shape), where=totals > 0)
    # rows: truth x prediction pairs; columns: steps
    grid = shares.reshape(steps, c * c).T
    fig, ax = plt.subplots(figsize=(max(6.0, 0.35 * steps + 2), 0.5 * c * c + 1.5))
    image = ax.imshow(grid, aspect="auto", cmap="Blues", vmin=0, vmax=1)
    ax.set_yticks(range(c * c))
    ax.set_yticklabels(
        [f"{class_names[i]} -> {class_names[j]}" for i in range(c) for j in range(c)]
    )
    ax.set_xticks(range(steps))
    ax.set_xticklabels([str(t + 1) for t in range(steps)], fontsize=7)
    ax.set_xlabel("step")
    # two lines: one long line was cut at the figure's right edge
    ax.set_title(
        "sequential confusion\n(truth -> prediction, share of the truth class)", fontsize=10
    )
    fig.colorbar(image, ax=ax, fraction=0.03)
    return _save(fig, path)


def plot_learning_curves(
    curves: dict[str, list[tuple[int, float]]],
    path: str | Path,
    *,
    reference: dict[str, float] | None = None,
    title: str = "validation macro-F1",
) -> Path:
    """Validation macro-F1 per epoch of several runs, with optional reference lines.

    Parameters
    ----------
    curves
        Run name -> ``(epoch, macro-F1 in [0, 1])`` points.
    path
        Output file (PNG or SVG by suffix).
    reference
        Run name -> a reference macro-F1 in percent (e.g. the paper's), drawn dashed.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for i, (name, points) in enumerate(curves.items()):
        color = f"C{i % 10}"
        if points:
            epochs, scores = zip(*sorted(points), strict=True)
            ax.plot(epochs, [100 * s for s in scores], marker=".", color=color, label=name)
        if reference and name in reference:
            ax.axhline(reference[name], color=color, linestyle="--", linewidth=0.8)
    _epoch_axes(ax, title + ("\n(dashed: the paper's test macro-F1)" if reference else ""), 8)
    return _save(fig, path)


def plot_fit_curves(
    histories: dict[str, list[tuple[int, float | None, float]]],
    path: str | Path,
    *,
    title: str = "training against validation macro-F1",
) -> Path:
    """Training (dashed) and validation (solid) macro-F1 per epoch of several runs.

    Parameters
    ----------
    histories
        Run name -> ``(epoch, training macro-F1 or None, validation macro-F1)`` points,
        macro-F1 in [0, 1].
    path
        Output file (PNG or SVG by suffix).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for i, (name, points) in enumerate(histories.items()):
        color = f"C{i % 10}"
        points = sorted(points)
        ax.plot(
            [e for e, _, _ in points],
            [100 * v for _, _, v in points],
            marker=".",
            color=color,
            label=f"{name} (validation)",
        )
        trained = [(e, t) for e, t, _ in points if t is not None]
        if trained:
            ax.plot(
                [e for e, _ in trained],
                [100 * t for _, t in trained],
                linestyle="--",
                linewidth=0.9,
                color=color,
                label=f"{name} (training)",
            )
    _epoch_axes(ax, title, 7)
    return _save(fig, path)
