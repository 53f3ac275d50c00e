"""The dataset card: ``README.md`` in the dataset directory, with the class-ratio plot (paper Fig. 3)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pipeline.config import DataConfig
from pipeline.generate import read_timings
from pipeline.shards import iter_dataset, read_manifest
from rex.annotate import CLASS_NAMES, class_ratio_per_step

SPLITS = ("train", "val", "test", "cf")


def class_ratios(directory: Path, num_classes: int) -> tuple[np.ndarray, np.ndarray]:
    """Overall class shares and shares per step over every vehicle route of a split."""
    sequences = [labels for sample in iter_dataset(directory) for labels in sample.labels]
    if not sequences:
        return np.zeros(num_classes), np.zeros((0, num_classes))
    flat = np.concatenate([np.asarray(s) for s in sequences])
    overall = np.bincount(flat, minlength=num_classes) / flat.size
    return overall, class_ratio_per_step(sequences, num_classes)


def plot_ratios(per_step: np.ndarray, names: tuple[str, ...], path: Path) -> None:
    """Stacked class share per step, written as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2))
    steps = np.arange(1, per_step.shape[0] + 1)
    ax.stackplot(steps, per_step.T * 100, labels=names)
    ax.set_xlabel("step")
    ax.set_ylabel("share of edges (%)")
    ax.set_xlim(1, max(steps[-1], 2))
    ax.set_ylim(0, 100)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_card(config: DataConfig) -> Path:
    """Write ``<output>/README.md`` (atomically) and ``class_ratio_train.png``."""
    root = Path(config.output)
    names = CLASS_NAMES[config.problem]
    lines = [
        f"# {config.problem}-{config.customers} dataset",
        "",
        f"Config hash `{config.hash()}`. N counts customers; the depot is extra "
        "(the reference's TSPTW counted the depot inside N).",
        "",
        "```yaml",
        OmegaConf.to_yaml(OmegaConf.structured(config)).rstrip(),
        "```",
        "",
        "| split | shards | samples | bytes | rejected instances | solve s/sample | annotate s/sample |",
        "|---|---|---|---|---|---|---|",
    ]
    rejections = []
    for split in SPLITS:
        entries = read_manifest(root / split)
        rejected = []
        for path in sorted((root / split).glob("*.rejected.json")):
            rejected += json.loads(path.read_text())
        rejections += [(split, r["seed"], r["reason"]) for r in rejected]
        timings = read_timings(root / split)
        solve = np.mean([t.solve_seconds for t in timings]) if timings else float("nan")
        annotate = np.mean([t.annotate_seconds for t in timings]) if timings else float("nan")
        lines.append(
            f"| {split} | {len(entries)} | {sum(e.samples for e in entries.values())} | "
            f"{sum(e.bytes for e in entries.values())} | {len(rejected)} | "
            f"{solve:.3f} | {annotate:.3f} |"
        )
    lines += [
        "",
        "## Class ratios",
        "",
        "| split | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    train_per_step = None
    for split in SPLITS:
        overall, per_step = class_ratios(root / split, len(names))
        lines.append(f"| {split} | " + " | ".join(f"{100 * v:.1f} %" for v in overall) + " |")
        if split == "train":
            train_per_step = per_step
    if train_per_step is not None and train_per_step.size:
        plot_ratios(train_per_step, names, root / "class_ratio_train.png")
        lines += [
            "",
            "Share of each class per step (train split, the paper's Fig. 3):",
            "",
            "![class ratio per step](class_ratio_train.png)",
        ]
    lines += ["", "## Rejected instances", ""]
    lines += [f"- {split} seed {seed}: {reason}" for split, seed, reason in rejections] or ["none"]
    card = root / "README.md"
    tmp = root / ".README.md.tmp"
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, card)
    return card
