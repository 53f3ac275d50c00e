"""The edge classifier as a LightningModule: one shared step for train / val / test."""

from __future__ import annotations

from dataclasses import asdict

import lightning as L
import numpy as np
import torch

from rex.metrics import f1_per_step, macro_f1, per_class_f1, sequential_confusion
from rex.model import ClassifierConfig, EdgeClassifier, LossConfig, RouteBatch, edge_loss
from rex.problems.compared import CLASS_NAMES


def route_sequences(batch: RouteBatch, predicted: torch.Tensor) -> tuple[list, list]:
    """(truth, prediction) label sequences of every route of a batch, padding dropped."""
    lengths = batch.step_mask.sum(dim=1).tolist()
    truth = batch.labels.cpu().numpy()
    pred = predicted.cpu().numpy()
    return (
        [truth[i, :k] for i, k in enumerate(lengths)],
        [pred[i, :k] for i, k in enumerate(lengths)],
    )


class EdgeClassifierModule(L.LightningModule):
    """Trains an :class:`~rex.model.EdgeClassifier` with the configured loss (Adam).

    Parameters
    ----------
    model
        Keyword arguments of :class:`~rex.model.ClassifierConfig` (``problem`` included).
    loss
        Keyword arguments of :class:`~rex.model.LossConfig`.
    lr
        Adam learning rate (paper: 1e-3; 1e-4 for CVRP-50).
    schedule
        Keyword arguments of :class:`~pipeline.training.config.OptimSection`'s
        schedule fields (``schedule``, ``plateau_*``, ``min_lr``); None: constant.
    weight_decay
        AdamW's decoupled weight decay; 0 (the paper's): plain Adam.
    """

    def __init__(
        self,
        model: dict,
        loss: dict,
        lr: float = 1e-3,
        schedule: dict | None = None,
        weight_decay: float = 0.0,
    ) -> None:
        super().__init__()
        # in the checkpoint, not in the logger: training logs its own flat parameters once
        self.save_hyperparameters(logger=False)
        self.model_config = ClassifierConfig(**model)
        self.loss_config = LossConfig(**loss)
        self.model = EdgeClassifier(self.model_config)
        self.class_names = CLASS_NAMES[self.model_config.problem]
        self._seen: dict[str, tuple[list, list]] = {}
        self.results: dict[str, dict] = {}
        self.train_routes = 0  # routes trained on, for the throughput figure
        self._losses: dict[str, list[float]] = {}  # per stage: [sum of loss x routes, routes]
        #: each stage's mean loss over its last finished epoch (the epoch history reads it)
        self.epoch_loss: dict[str, float] = {}

    def forward(self, batch: RouteBatch) -> torch.Tensor:
        return self.model(batch)

    def configure_optimizers(self):
        decay = self.hparams.weight_decay
        if decay > 0:
            optimizer = torch.optim.AdamW(self.parameters(), lr=self.hparams.lr, weight_decay=decay)
        else:
            optimizer = torch.optim.Adam(self.parameters(), lr=self.hparams.lr)
        schedule = self.hparams.schedule or {}
        if schedule.get("schedule", "constant") == "constant":
            return optimizer
        plateau = torch.optim.lr_scheduler.ReduceLROnPlateau(
            optimizer,
            mode="max",
            factor=schedule["plateau_factor"],
            patience=schedule["plateau_patience"],
            threshold=schedule["plateau_threshold"],
            threshold_mode="abs",  # macro-F1 points, not a share of the score
            min_lr=schedule["min_lr"],
        )
        return {
            "optimizer": optimizer,
            "lr_scheduler": {"scheduler": plateau, "monitor": "val_macro_f1", "interval": "epoch"},
        }

    def _common_step(self, batch: RouteBatch, stage: str) -> torch.Tensor:
        logits = self.model(batch)
        loss = edge_loss(logits, batch.labels, self.loss_config)
        self.log(
            f"{stage}_loss",
            loss,
            batch_size=batch.num_routes,
            on_step=stage == "train",
            on_epoch=True,
            prog_bar=True,
        )
        total = self._losses.setdefault(stage, [0.0, 0])
        total[0] += float(loss.detach()) * batch.num_routes
        total[1] += batch.num_routes
        truth, predicted = route_sequences(batch, logits.detach().argmax(dim=-1))
        seen = self._seen.setdefault(stage, ([], []))
        seen[0].extend(truth)
        seen[1].extend(predicted)
        return loss

    def training_step(self, batch, batch_idx):
        self.train_routes += batch.num_routes
        return self._common_step(batch, "train")

    def validation_step(self, batch, batch_idx):
        self._common_step(batch, "val")

    def test_step(self, batch, batch_idx):
        self._common_step(batch, "test")

    def _epoch_metrics(self, stage: str) -> None:
        truth, predicted = self._seen.pop(stage, ([], []))
        loss_sum, routes = self._losses.pop(stage, (0.0, 0))
        if routes:
            self.epoch_loss[stage] = loss_sum / routes
        if not truth:
            return
        c = self.model_config.num_classes
        flat_truth, flat_pred = np.concatenate(truth), np.concatenate(predicted)
        score = macro_f1(flat_truth, flat_pred, c)
        # callbacks monitor the share (the unit of the config's thresholds); MLflow gets per
        # cent, the unit of every table, report and CLI line, and its name says so
        self.log(f"{stage}_macro_f1", score, logger=False)
        self.log(f"{stage}_macro_f1_pct", 100 * score)
        for name, f1 in zip(self.class_names, per_class_f1(flat_truth, flat_pred, c), strict=True):
            if not np.isnan(f1):
                self.log(f"{stage}_f1_pct_{name}", 100 * float(f1))
        self.results[stage] = {
            "macro_f1": macro_f1(flat_truth, flat_pred, c),
            "per_class_f1": per_class_f1(flat_truth, flat_pred, c).tolist(),
            "f1_per_step": f1_per_step(truth, predicted, c).tolist(),
            "confusion": sequential_confusion(truth, predicted, c),
            "routes": len(truth),
        }

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        # a checkpoint inside an epoch (IntervalCheckpoint) carries the epoch's training
        # figures so far, so the resumed epoch's loss and macro-F1 cover all its batches;
        # at an epoch end they were already turned into the epoch's figures (nothing here)
        truth, predicted = self._seen.get("train", ([], []))
        if not truth:
            return
        # tensors and plain numbers: Lightning reads checkpoints with torch's weights-only loader
        checkpoint["rex_running_train"] = {
            "lengths": torch.tensor([len(t) for t in truth], dtype=torch.int32),
            "truth": torch.from_numpy(np.concatenate(truth).astype(np.int8)),
            "predicted": torch.from_numpy(np.concatenate(predicted).astype(np.int8)),
            "loss": [float(v) for v in self._losses.get("train", [0.0, 0])],
        }

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        running = checkpoint.get("rex_running_train")
        if running is None:
            return
        cuts = np.cumsum(running["lengths"].numpy())[:-1]
        self._seen["train"] = (
            np.split(running["truth"].numpy().astype(np.int64), cuts),
            np.split(running["predicted"].numpy().astype(np.int64), cuts),
        )
        self._losses["train"] = [float(running["loss"][0]), int(running["loss"][1])]

    def on_validation_epoch_start(self) -> None:
        # validation runs after the epoch's training batches and before on_train_epoch_end:
        # the training figures are complete here, so one epoch's history row holds both
        if not self.trainer.sanity_checking:
            self._epoch_metrics("train")

    def on_train_epoch_end(self) -> None:
        self._epoch_metrics("train")  # an epoch without validation; otherwise nothing left

    def on_validation_epoch_end(self) -> None:
        self._epoch_metrics("val")

    def on_test_epoch_end(self) -> None:
        self._epoch_metrics("test")

    def describe(self) -> dict:
        """The model and loss settings as flat parameters (for tracking)."""
        params = {f"model.{k}": v for k, v in asdict(self.model_config).items()}
        params.update({f"loss.{k}": v for k, v in asdict(self.loss_config).items()})
        params["lr"] = self.hparams.lr
        params["weight_decay"] = self.hparams.weight_decay
        params["parameters"] = self.model.parameter_count()
        return params
