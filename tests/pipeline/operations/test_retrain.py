"""Scheduled retraining against a real mlflow server: promote, no-op, reject, lock."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("mlflow")

from mlflow.tracking import MlflowClient

from pipeline.dataset.config import load_config
from pipeline.dataset.samples import make_shard, missing_shards, save_shard
from pipeline.operations.retrain import RetrainBusy, _Lock, retrain
from pipeline.training.config import load_train_config
from tests.conftest import trains
from tests.pipeline.conftest import TINY, TINY_MODEL

NAME = "ec-retrain-test"


def config(url, out, *extra):
    return load_train_config(
        "configs/model/ec_ce.yaml",
        [*TINY_MODEL, "trainer.max_epochs=2", f"output={out}", f"tracking.uri={url}", *extra],
    )


def growing(root):
    """A dataset of 60 training instances (10 shards) whose shards arrive over time."""
    return load_config(None, [*TINY, f"output={root}", "splits.train=60"])


def add_train_shard(root, index):
    """Shard ``index`` of the growing dataset's train split arrives."""
    config = growing(root)
    save_shard(config, make_shard(config, "train", index))


def first_shards(root):
    """The growing dataset as it first is: train shards 0-3, all of val, test and cf."""
    config = growing(root)
    for split, index in missing_shards(config):
        if split != "train" or index < 4:
            save_shard(config, make_shard(config, split, index))


@trains
def test_promote_then_nothing_new_then_reject(mlflow_server, tmp_path):
    """Retraining promotes a first model, finds nothing new, then rejects one short of the margin."""
    url, _ = mlflow_server
    data = tmp_path / "data"
    first_shards(data)  # one config: its later shards arrive as the job goes on
    client = MlflowClient(url)

    first = retrain(config(url, tmp_path / "r1"), data, NAME)
    assert first.action == "promoted" and first.reason == "no champion yet"
    assert client.get_model_version_by_alias(NAME, "champion").version == first.candidate_version
    assert len(first.new_shards) == 4  # every train shard was new

    second = retrain(config(url, tmp_path / "r2"), data, NAME)
    assert second.action == "nothing-new" and "no train shard arrived" in second.reason
    assert second.candidate_version is None  # nothing was trained

    add_train_shard(data, 9)  # a shard of the same config arrives
    # a candidate that cannot beat the champion by the margin: trained with lr ~ 0
    third = retrain(config(url, tmp_path / "r3", "optim.lr=1e-12"), data, NAME, margin=0.5)
    assert third.action == "rejected" and "needs +0.5" in third.reason
    assert third.new_shards == ["shard-000009.tar"]
    assert third.champion_version == first.candidate_version
    assert client.get_model_version_by_alias(NAME, "champion").version == first.candidate_version
    tags = client.get_model_version(NAME, third.candidate_version).tags
    assert "needs +0.5" in tags["rejected_reason"]


def test_two_runs_at_once_cannot_both_proceed(tmp_path):
    """A second retraining while one holds the lock is refused."""
    with _Lock(tmp_path / "retrain.lock"):
        with pytest.raises(RetrainBusy, match="another retraining holds"):
            with _Lock(tmp_path / "retrain.lock"):
                pass


@pytest.mark.mlflow  # it opens a real store first (seconds of migrations)
def test_a_missing_dataset_is_an_error_not_nothing_new(tmp_path):
    """A missing dataset is an error, not "nothing new"."""
    from rex.errors import RexError

    with pytest.raises(RexError, match="has no train split"):
        retrain(config(f"sqlite:///{tmp_path}/m.db", tmp_path / "r"), tmp_path / "none", NAME)
