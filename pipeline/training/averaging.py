"""Checkpoint averaging: the mean weights of the epochs best on validation, chosen on validation.

With ``trainer.average_top_k = k`` (k >= 2) a run keeps the weights of its k epochs
with the highest validation macro-F1 (``checkpoints/top/``). When training ends,
their element-wise mean is scored on the validation split beside the best epoch
alone, by the same function; only if the mean scores higher does it become the run's
model (``checkpoints/averaged.ckpt``, tested and exported instead of ``best.ckpt``).
The test split plays no part in the choice. The run record keeps both validation
figures, the epochs averaged and the choice.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from lightning.pytorch.callbacks import ModelCheckpoint

AVERAGED = "averaged.ckpt"


@dataclass(frozen=True)
class Averaging:
    """What averaging found: the epochs averaged, both validation figures, and the choice."""

    k: int
    epochs: list[int]
    val_macro_f1: float  # of the averaged weights
    best_val_macro_f1: float  # of the best epoch alone, scored the same way
    chosen: bool
    checkpoint: str | None  # the averaged checkpoint when chosen


class TopCheckpoints(ModelCheckpoint):
    """A :class:`ModelCheckpoint` whose resumable state does not collide with the run's
    ``best.ckpt`` callback (Lightning keys a callback's state by its monitor and mode only)."""

    @property
    def state_key(self) -> str:
        return self._generate_state_key(
            kept="top for averaging", monitor=self.monitor, mode=self.mode
        )


def top_checkpoints(run_dir: Path, k: int) -> TopCheckpoints:
    """A callback keeping the weights of the ``k`` epochs best on validation macro-F1."""
    return TopCheckpoints(
        dirpath=run_dir / "checkpoints" / "top",
        filename="epoch-{epoch}",
        monitor="val_macro_f1",
        mode="max",
        save_top_k=k,
        save_weights_only=True,
        enable_version_counter=False,
    )


def mean_state_dict(paths: list[str]) -> dict:
    """The element-wise mean of the checkpoints' weights (integer buffers from the first)."""
    states = [torch.load(p, map_location="cpu", weights_only=True)["state_dict"] for p in paths]
    mean = {}
    for key, value in states[0].items():
        if value.is_floating_point():
            mean[key] = sum(s[key].double() for s in states).div(len(states)).to(value.dtype)
        else:
            mean[key] = value
    return mean


def _classifier(module, state_dict: dict):
    """The module's classifier carrying ``state_dict`` (a LightningModule's keys, ``model.*``)."""
    from rex.model import EdgeClassifier

    model = EdgeClassifier(module.model_config)
    model.load_state_dict({k.removeprefix("model."): v for k, v in state_dict.items()})
    return model.eval()


def choose_average(module, top: ModelCheckpoint, best_path: str, val_dir: Path, val_limit):
    """Score the mean of ``top``'s checkpoints and the best one on the validation split;
    write the mean as ``averaged.ckpt`` beside the best when it scores higher.

    Returns None when fewer than two epochs were kept (nothing to average).
    """
    from pipeline.table1.evaluation import classifier_macro_f1, load_split

    kept = sorted(top.best_k_models, key=lambda p: float(top.best_k_models[p]), reverse=True)
    if len(kept) < 2:
        return None
    samples = load_split(val_dir, val_limit)
    mean = mean_state_dict(kept)
    best = torch.load(best_path, map_location="cpu", weights_only=False)
    averaged_f1 = classifier_macro_f1(_classifier(module, mean), samples)
    best_f1 = classifier_macro_f1(_classifier(module, best["state_dict"]), samples)
    # file names carry Lightning's 0-based epoch; records and histories count from 1
    epochs = sorted(int(Path(p).stem.split("=")[-1]) + 1 for p in kept)
    chosen = averaged_f1 > best_f1
    path = None
    if chosen:
        from rex.atomic import atomic_file

        path = str(Path(best_path).with_name(AVERAGED))
        with atomic_file(Path(path), "wb") as handle:
            torch.save({**best, "state_dict": mean}, handle)
    return Averaging(top.save_top_k, epochs, averaged_f1, best_f1, chosen, path)
