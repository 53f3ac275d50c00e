"""Shard-backed classifier data: worker splits, limits, shuffles, corrupted shards."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

import lightning as L  # noqa: E402
from torch.utils.data import DataLoader  # noqa: E402

from pipeline.dataset.shards import ShardError  # noqa: E402
from pipeline.training.data import RouteDataModule, RouteShards, dataset_problem  # noqa: E402
from pipeline.training.module import EdgeClassifierModule  # noqa: E402


def keys_of(dataset, workers=0):
    """(tail sequence) of every example a loader yields, as hashable keys."""
    loader = DataLoader(dataset, batch_size=None, num_workers=workers)
    return [
        tuple(example.tails[0].tolist()) + tuple(example.node_features[1]) for example in loader
    ]


def test_two_workers_read_every_sample_exactly_once(tiny_dataset):
    """Shards are split between DataLoader workers: nothing twice, nothing missing."""
    alone = keys_of(RouteShards(tiny_dataset / "train"))
    split = keys_of(RouteShards(tiny_dataset / "train"), workers=2)
    assert len(alone) == 24 and sorted(alone) == sorted(split)


def test_limit_takes_the_first_samples_in_manifest_order(tiny_dataset):
    """A limit takes the first samples in manifest order."""
    full = keys_of(RouteShards(tiny_dataset / "train"))
    assert keys_of(RouteShards(tiny_dataset / "train", limit=9)) == full[:9]
    assert len(RouteShards(tiny_dataset / "train", limit=9)) == 9


def test_shuffle_repeats_per_epoch_and_changes_between_epochs(tiny_dataset):
    """The shuffle is the same for an epoch each time and differs between epochs."""

    def epoch(e):
        data = RouteShards(tiny_dataset / "train", shuffle=True, seed=3, buffer=8)
        data.set_epoch(e)
        return keys_of(data)

    assert epoch(0) == epoch(0)
    assert epoch(0) != epoch(1)
    assert sorted(epoch(0)) == sorted(epoch(1))


def test_a_resumed_epoch_yields_the_batches_its_stopped_run_had_not_trained(tiny_dataset):
    """ResumableLoader: a saved place (epoch, batches) skips those batches of that epoch only."""
    from pipeline.training.data import ResumableLoader
    from rex.model.inputs import collate

    def loader(epoch):
        data = RouteShards(tiny_dataset / "train", shuffle=True, seed=3, buffer=8)
        data.set_epoch(epoch)
        return ResumableLoader(data, batch_size=5, collate_fn=collate)

    def tails(batches):
        return [b.tails.tolist() for b in batches]

    whole = tails(loader(2))
    stopped = loader(2)
    stopped.trained = lambda: 3
    state = stopped.state_dict()
    assert state == {"epoch": 2, "batches": 3}
    resumed = loader(2)
    resumed.load_state_dict(state)
    assert tails(resumed) == whole[3:] and len(resumed) == len(whole) == 5
    assert tails(resumed) == whole  # the skip is for the resumed epoch's first pass only
    other = loader(3)
    other.load_state_dict(state)  # a place in epoch 2 says nothing of epoch 3
    assert len(tails(other)) == 5
    ended = loader(2)
    ended.load_state_dict({"epoch": 2, "batches": 5})  # an epoch-end checkpoint: no skip
    assert tails(ended) == whole


def test_dataset_problem_is_read_from_the_data(tiny_dataset):
    """The problem and size are read from the shards themselves."""
    assert dataset_problem(tiny_dataset / "train") == ("tsptw", 8)


def test_a_corrupted_shard_is_a_clear_error_naming_it(tiny_dataset, tmp_path):
    """Flip one byte in a copy of the val split: reading it raises ShardError with its name."""
    import shutil

    copy = tmp_path / "val"
    shutil.copytree(tiny_dataset / "val", copy)
    shard = copy / "shard-000000.tar"
    data = bytearray(shard.read_bytes())
    data[700] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(ShardError, match=r"shard-000000\.tar.*sha256"):
        keys_of(RouteShards(copy))


def test_a_missing_split_is_named(tmp_path):
    """A split with no shards is an error saying so."""
    with pytest.raises(ShardError, match="no shards"):
        RouteShards(tmp_path / "nothing")


class BatchRecorder(L.Callback):
    """Keeps the coordinates of every batch the model is given, per stage."""

    def __init__(self):
        self.seen = {"train": [], "val": []}

    def on_train_batch_start(self, trainer, module, batch, batch_idx):
        self.seen["train"].append(batch.graphs.clone())

    def on_validation_batch_start(self, trainer, module, batch, batch_idx, dataloader_idx=0):
        self.seen["val"].append(batch.graphs.clone())


def batches_given(tiny_dataset, augment):
    """What a real Lightning fit of one epoch hands the model, with ``augment``."""
    data = RouteDataModule(str(tiny_dataset), batch_size=8, augment=augment, seed=7)
    module = EdgeClassifierModule(
        {"problem": "tsptw", "hidden": 8, "heads": 2, "feedforward": 8}, {"name": "ce"}
    )
    recorder = BatchRecorder()
    trainer = L.Trainer(
        max_epochs=1,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        num_sanity_val_steps=0,
        callbacks=[recorder],
    )
    trainer.fit(module, datamodule=data)
    return recorder.seen


def test_dihedral_augmentation_moves_training_inputs_only_and_repeats(tiny_dataset):
    """Training batches moved (same distances), validation as stored, one seed one draw."""
    plain = batches_given(tiny_dataset, "none")
    moved = batches_given(tiny_dataset, "dihedral")
    again = batches_given(tiny_dataset, "dihedral")
    assert all(torch.equal(a, b) for a, b in zip(moved["train"], again["train"], strict=True))
    assert all(torch.equal(a, b) for a, b in zip(moved["val"], plain["val"], strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(moved["train"], plain["train"], strict=True))
    for a, b in zip(moved["train"], plain["train"], strict=True):
        assert torch.equal(a[..., 2:], b[..., 2:])
        assert torch.allclose(
            torch.cdist(a[..., :2], a[..., :2]), torch.cdist(b[..., :2], b[..., :2]), atol=1e-5
        )
