"""A tiny labelled TSPTW dataset made once per test session (in-process, no Ray)."""

from __future__ import annotations

import pytest

from pipeline.config import load_config
from pipeline.generate import ShardTools, make_shard, missing_shards, save_shard

TINY = [
    "problem=tsptw",
    "customers=8",
    "splits.train=24",
    "splits.val=6",
    "splits.test=6",
    "splits.cf=4",
    "shard_size=6",
    "route_solver.options.solution_limit=30",
]

# a classifier small enough to train in a second or two
TINY_MODEL = ["model.hidden=16", "model.heads=2", "model.feedforward=16", "optim.batch_size=8"]


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """Directory of a verified 24/6/6/4 TSPTW-8 dataset."""
    root = tmp_path_factory.mktemp("tiny") / "tsptw8"
    config = load_config(None, [*TINY, f"output={root}"])
    tools = ShardTools.for_config(config)
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index, tools))
    return root
