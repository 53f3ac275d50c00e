"""Shard-backed classifier data: worker splits, limits, shuffles, corrupted shards."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from torch.utils.data import DataLoader  # noqa: E402

from pipeline.routes_data import RouteShards, dataset_problem  # noqa: E402
from pipeline.shards import ShardError  # noqa: E402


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
    full = keys_of(RouteShards(tiny_dataset / "train"))
    assert keys_of(RouteShards(tiny_dataset / "train", limit=9)) == full[:9]
    assert len(RouteShards(tiny_dataset / "train", limit=9)) == 9


def test_shuffle_repeats_per_epoch_and_changes_between_epochs(tiny_dataset):
    def epoch(e):
        data = RouteShards(tiny_dataset / "train", shuffle=True, seed=3, buffer=8)
        data.set_epoch(e)
        return keys_of(data)

    assert epoch(0) == epoch(0)
    assert epoch(0) != epoch(1)
    assert sorted(epoch(0)) == sorted(epoch(1))


def test_dataset_problem_is_read_from_the_data(tiny_dataset):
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
    with pytest.raises(ShardError, match="no shards"):
        RouteShards(tmp_path / "nothing")
