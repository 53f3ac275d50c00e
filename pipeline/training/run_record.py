"""The files a training run leaves behind, read without Lightning or torch.

``run.json`` (:class:`TrainResult`, written when a run ends), ``history.json`` (every
epoch's figures, written after each epoch by
:class:`~pipeline.training.epoch_history.EpochHistory`) and ``progress.json`` (where the
running epoch is, :class:`~pipeline.training.epoch_progress.EpochProgress`). Tables, shipping and the
experiment's ``--status`` read only these, so they need not import the training stack.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

from rex.errors import RexError

HISTORY = "history.json"
#: where a running epoch is (:class:`~pipeline.training.epoch_progress.EpochProgress`)
PROGRESS = "progress.json"


@dataclass(frozen=True)
class TrainResult:
    """What a training run produced (also written as ``run.json``)."""

    run_dir: str
    run_id: str
    tracking_uri: str
    experiment: str
    problem: str
    customers: int
    name: str
    best_checkpoint: str
    classifier: str
    val_macro_f1: float
    test_macro_f1: float
    registered_model: str
    model_version: str
    train_routes_per_second: float
    peak_rss_mb: float
    epochs: int
    # added later: absent from older run.json files
    train_routes: int | None = None  # training split size used (data.train_limit applied)
    precision: str | None = None
    hardware: str | None = None
    train_seconds: float | None = None  # wall time of all epochs, across resumes
    augment: str | None = None  # data.augment of the run ("none", "dihedral")
    # wall seconds from the run's first start to its end (stops between resumes included)
    wall_seconds: float | None = None
    data_version: int | None = None  # of the training data (pipeline/dataset/provenance.py)
    commit: str | None = None  # of the code that finished the run
    # of the code that trained it, in order: a run resumed by other code has several
    # ("unrecorded" first: it started before they were kept)
    commits: list[str] | None = None
    data: str | None = None  # the dataset directory it trained on
    # trainer.average_top_k: the epochs averaged, both validation figures, the choice
    averaging: dict | None = None


def read_run(run_dir: str | os.PathLike) -> TrainResult:
    """The :class:`TrainResult` a finished run wrote into ``run_dir``."""
    path = Path(run_dir) / "run.json"
    try:
        result = TrainResult(**json.loads(path.read_text()))
    except (OSError, ValueError, TypeError) as exc:
        raise RexError(f"{str(run_dir)!r} is not a finished training run ({path}: {exc})") from None
    # the files are the ones in this directory, wherever it was copied or moved to
    # (run.json's absolute paths may name the original)
    return replace(
        result,
        run_dir=str(Path(run_dir)),
        classifier=str(Path(run_dir) / "classifier.pt"),
        best_checkpoint=str(Path(run_dir) / "checkpoints" / "best.ckpt"),
    )


def read_history(run_dir: str | os.PathLike) -> dict | None:
    """A run's ``history.json`` (``max_epochs`` and ``epochs`` rows), None when it has none."""
    path = Path(run_dir) / HISTORY
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def read_progress(run_dir: str | os.PathLike) -> dict | None:
    """A running training's ``progress.json`` (its epoch, batches done of ``of``, seconds per
    batch), None when it has none or it cannot be read."""
    try:
        return json.loads((Path(run_dir) / PROGRESS).read_text())
    except (OSError, ValueError):
        return None
