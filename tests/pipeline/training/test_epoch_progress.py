"""progress.json gives every epoch's pace, the second and later epochs of one process included."""

from __future__ import annotations

import json

import pytest

pytestmark = [pytest.mark.training]


def test_every_epoch_of_a_run_reports_its_seconds_per_batch(tmp_path):
    """With a real Lightning Trainer over 3 epochs, each epoch's last progress has a positive pace."""
    import lightning as L
    import torch
    from torch.utils.data import DataLoader, TensorDataset

    from pipeline.training.epoch_progress import EpochProgress

    class Tiny(L.LightningModule):
        """One linear layer: the epochs are what is under test."""

        def __init__(self):
            super().__init__()
            self.layer = torch.nn.Linear(2, 1)

        def training_step(self, batch, batch_idx):
            return self.layer(batch[0]).sum()

        def configure_optimizers(self):
            return torch.optim.SGD(self.parameters(), lr=0.01)

    seen = []

    class Reader(L.Callback):
        """Reads progress.json as each epoch ends (after EpochProgress wrote it)."""

        def on_train_epoch_end(self, trainer, pl_module):
            seen.append(json.loads((tmp_path / "progress.json").read_text()))

    loader = DataLoader(TensorDataset(torch.randn(20, 2)), batch_size=4)
    L.Trainer(
        max_epochs=3, callbacks=[EpochProgress(tmp_path, 3, seconds=0.0), Reader()],
        logger=False, enable_checkpointing=False, enable_progress_bar=False,
        enable_model_summary=False,
    ).fit(Tiny(), loader)  # fmt: skip
    assert [p["epoch"] for p in seen] == [1, 2, 3]
    assert all(p["batches"] == p["of"] == 5 for p in seen)
    assert all(p["seconds_per_batch"] is not None and p["seconds_per_batch"] > 0 for p in seen)
