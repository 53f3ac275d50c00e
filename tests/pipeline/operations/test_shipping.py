"""Shipped classifiers: shipped from a run, loaded by name, checked against their recorded figures."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from pipeline.dataset.config import load_config
from pipeline.operations.shipping import check, ship
from rex.errors import RexError
from rex.model import load_classifier
from tests.pipeline.conftest import TINY, run_job_watching_torch, train_tiny

pytestmark = pytest.mark.training


@pytest.fixture(scope="module")
def shipped(tiny_dataset, tmp_path_factory):
    """A tiny EC shipped as ``tsptw8/ec_ce`` into a models folder of its own."""
    root = tmp_path_factory.mktemp("ship")
    run = train_tiny(tiny_dataset, root, epochs=1)
    config = load_config(None, [*TINY, f"output={tiny_dataset}"])
    record = ship(run.run_dir, config, root / "models" / "tsptw8" / "ec_ce", shards=2)
    return root / "models", record, tiny_dataset


def test_a_shipped_model_loads_by_name_and_records_its_figures(shipped, monkeypatch):
    """``load_classifier("tsptw8/ec_ce")`` finds it; model.json keeps the row and shard figures."""
    models, record, _ = shipped
    monkeypatch.setenv("REX_MODELS", str(models))
    model = load_classifier("tsptw8/ec_ce")
    assert model.config.problem == "tsptw" and model.trained_customers == 8
    assert load_classifier("tsptw8").config == model.config  # a bare table name means ec_ce
    assert set(record.shard_macro_f1) == {"shard-000000.tar"}  # TINY's test split: 1 shard
    manifest = json.loads((shipped[2] / "test" / "manifest.json").read_text())["shards"]
    assert record.shard_sha256 == {"shard-000000.tar": manifest[0]["sha256"]}
    assert record.weights in ("float16", "float32")
    card = (models / "tsptw8" / "ec_ce" / "README.md").read_text()
    assert 'load_classifier("tsptw8/ec_ce")' in card and "Data version 2:" in card
    assert record.training["train_macro_f1"] is not None  # from the run's history.json
    assert f"Ran {record.epochs} epochs; the kept checkpoint (epoch " in card


def test_an_unknown_model_name_lists_the_shipped_ones(shipped, monkeypatch):
    """A name with no weights is refused, naming the shipped models."""
    models, _, _ = shipped
    monkeypatch.setenv("REX_MODELS", str(models))
    with pytest.raises(RexError, match=r"no shipped classifier 'tsptw8/ec_magic'.*tsptw8/ec_ce"):
        load_classifier("tsptw8/ec_magic")


def test_the_check_command_refuses_an_unknown_name_before_importing_torch(shipped, monkeypatch):
    """``jobs/check_model.py --model tsptw8/ec_magic``: one line naming the shipped ones, exit 2."""
    monkeypatch.setenv("REX_MODELS", str(shipped[0]))
    code, torch_loaded, err = run_job_watching_torch(
        ["jobs/check_model.py", "--model", "tsptw8/ec_magic"]
    )
    assert (code, torch_loaded) == (2, False), err
    assert "no shipped classifier 'tsptw8/ec_magic'" in err and "tsptw8/ec_ce" in err
    assert len(err.strip().splitlines()) == 1


def test_the_check_regenerates_the_test_split_and_reproduces_the_figures(shipped, monkeypatch):
    """The test shards made again from the config score exactly what was recorded."""
    models, record, _ = shipped
    monkeypatch.setenv("REX_MODELS", str(models))
    result = check("tsptw8/ec_ce", shards=1)
    assert result.ok
    assert result.data_differs == ()  # made again here, byte for byte as it was scored
    recorded, recomputed = result.compared["shard-000000.tar"]
    assert recorded == pytest.approx(recomputed, abs=1e-12)
    assert result.compared["test"][0] == record.test_macro_f1  # one shard is the whole split


def _check_altered(shipped, tmp_path, alter):
    """``jobs/check_model.py`` on a copy of the shipped model whose model.json ``alter`` edits."""
    models, _, _ = shipped
    altered = tmp_path / "models"
    shutil.copytree(models, altered)
    path = altered / "tsptw8" / "ec_ce" / "model.json"
    data = json.loads(path.read_text())
    alter(data)
    path.write_text(json.dumps(data))
    return subprocess.run(
        [sys.executable, "jobs/check_model.py", "--model", "tsptw8/ec_ce", "--shards", "1"],
        capture_output=True, text=True, timeout=300, env={**os.environ, "REX_MODELS": str(altered)},
    )  # fmt: skip


def test_the_check_command_fails_on_an_altered_figure(shipped, tmp_path):
    """A recorded figure the model does not reproduce: exit 1, both figures printed."""

    def raise_figure(data):
        data["shard_macro_f1"]["shard-000000.tar"] += 0.01

    done = _check_altered(shipped, tmp_path, raise_figure)
    assert done.returncode == 1, done.stderr
    report = json.loads(done.stdout)
    assert report["ok"] is False
    figures = report["macro_f1"]["shard-000000.tar"]
    assert figures["recorded"] == pytest.approx(figures["recomputed"] + 0.01)


def test_a_regenerated_shard_of_other_bytes_is_named_as_the_data_not_the_model(shipped, tmp_path):
    """A recorded sha256 the regenerated shard does not have: the check names that shard."""

    def change_hash(data):
        data["shard_sha256"]["shard-000000.tar"] = "0" * 64

    done = _check_altered(shipped, tmp_path, change_hash)
    assert done.returncode == 0, done.stderr  # the figures still agree: same model, same samples
    assert json.loads(done.stdout)["data_differs"] == ["shard-000000.tar"]
    assert "shard-000000.tar regenerated here differ" in done.stderr
