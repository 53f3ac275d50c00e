"""Training: Lightning run, best checkpoint, MLflow params/metrics/artifacts/registry, seeding."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
mlflow = pytest.importorskip("mlflow")

from mlflow.tracking import MlflowClient  # noqa: E402

from pipeline.dataset.config import ConfigError  # noqa: E402
from pipeline.operations.tracking import macro_f1_history  # noqa: E402
from pipeline.training.config import load_train_config  # noqa: E402
from pipeline.training.run_record import read_run  # noqa: E402
from pipeline.training.train import train  # noqa: E402
from rex.model import load_classifier  # noqa: E402
from tests.conftest import trains  # noqa: E402
from tests.pipeline.conftest import TINY_MODEL  # noqa: E402


def tiny_config(tmp_path, name="run", *extra):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    return load_train_config(
        "configs/model/ec_scbce.yaml",
        [
            *TINY_MODEL,
            "trainer.max_epochs=2",
            "trainer.accelerator=cpu",
            f"output={tmp_path}/{name}",
            f"tracking.uri={uri}",
            "tracking.experiment=tests",
            *extra,
        ],
    )


@pytest.fixture(scope="module")
def trained(tiny_dataset, tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("train")
    return tmp_path, train(tiny_config(tmp_path), tiny_dataset)


@trains
def test_a_run_leaves_checkpoint_weights_and_its_record(trained):
    """A training leaves its record and a classifier that loads with its config and trained N."""
    _, result = trained
    assert result.problem == "tsptw" and result.customers == 8 and result.epochs == 2
    assert read_run(result.run_dir) == result
    model = load_classifier(result.classifier)
    assert model.config.hidden == 16 and model.config.problem == "tsptw"
    assert model.trained_customers == 8  # what an explanation compares a route's size with
    assert 0.0 <= result.val_macro_f1 <= 1.0 and result.train_routes_per_second > 0


@trains
def test_mlflow_holds_params_epoch_metrics_figures_and_the_checkpoint(trained):
    """The MLflow run holds the params, per-epoch metrics in per cent, figures and the checkpoint."""
    _, result = trained
    client = MlflowClient(result.tracking_uri)
    run = client.get_run(result.run_id)
    assert run.data.params["model.hidden"] == "16"
    assert run.data.params["loss.name"] == "scbce"
    assert run.data.params["augment"] == "none"
    assert len(client.get_metric_history(result.run_id, "val_macro_f1_pct")) == 2
    # one unit in MLflow, the tables' and the CLI's: per cent, said in the name
    assert run.data.metrics["test_macro_f1_pct"] == pytest.approx(100 * result.test_macro_f1)
    assert not {"val_macro_f1", "test_macro_f1"} & set(run.data.metrics)
    assert {"val_f1_pct_route_length", "val_f1_pct_time_window"} <= set(run.data.metrics)
    files = {
        a.path
        for folder in ("figures", "checkpoint", "metrics")
        for a in client.list_artifacts(result.run_id, folder)
    }
    assert {
        "figures/confusion_test.png",
        "checkpoint/best.ckpt",
        "checkpoint/classifier.pt",
        "metrics/test_metrics.json",
    } <= files
    metrics = json.loads((Path(result.run_dir) / "test_metrics.json").read_text())
    assert metrics["macro_f1"] == pytest.approx(result.test_macro_f1)
    assert len(metrics["f1_per_step"]) == 9
    assert set(metrics["per_class_f1"]) == {"route_length", "time_window"}
    # TSPTW routes all have 9 edges: each step's confusion counts every test route once
    assert sum(map(sum, metrics["confusion_per_step"][0])) == metrics["routes"]
    version = client.get_model_version(result.registered_model, result.model_version)
    assert version.run_id == result.run_id and result.registered_model == "ec-tsptw8"


@trains
def test_each_split_read_is_an_mlflow_dataset_input_with_its_manifest_digest(trained, tiny_dataset):
    """The run's Datasets: train, val and test, each named, with its context and digest."""
    _, result = trained
    inputs = MlflowClient(result.tracking_uri).get_run(result.run_id).inputs.dataset_inputs
    found = {
        i.dataset.name: ({t.key: t.value for t in i.tags}["mlflow.data.context"], i.dataset.digest)
        for i in inputs
    }
    name = Path(tiny_dataset).name
    digest = hashlib.sha256((Path(tiny_dataset) / "val" / "manifest.json").read_bytes())
    assert set(found) == {f"{name}/train", f"{name}/val", f"{name}/test"}
    assert found[f"{name}/train"][0] == "training" and found[f"{name}/test"][0] == "test"
    assert found[f"{name}/val"] == ("validation", digest.hexdigest()[:12])
    assert found[f"{name}/train"][1] != found[f"{name}/val"][1]


@trains
def test_the_record_says_what_trained_on_what_and_how_long(trained, tiny_dataset):
    """run.json: training size, precision, hardware and the wall time of its epochs."""
    _, result = trained
    shards = json.loads((Path(tiny_dataset) / "train" / "manifest.json").read_text())["shards"]
    assert result.train_routes == sum(e["samples"] for e in shards)
    assert result.precision == "32-true"
    assert result.hardware.startswith(("CPU ", "GPU "))
    assert result.train_seconds > 0


@trains
def test_the_run_keeps_where_its_epoch_is_for_the_status(trained):
    """progress.json names the epoch being trained and its batches (the last epoch here)."""
    from pipeline.training.run_record import read_progress

    _, result = trained
    progress = read_progress(result.run_dir)
    assert progress["epoch"] == 2 and progress["max_epochs"] == 2
    assert progress["of"] == -(-result.train_routes // 8)  # batch 8
    assert 1 <= progress["batches"] <= progress["of"]


@trains
def test_best_checkpoint_is_the_best_validation_epoch(trained):
    """The kept classifier is the epoch of best validation macro-F1."""
    _, result = trained
    history = macro_f1_history(MlflowClient(result.tracking_uri), result.run_id, "val")
    assert result.val_macro_f1 == pytest.approx(max(f1 for _, f1 in history))


@trains
def test_same_seed_same_weights_and_a_new_registry_version(tiny_dataset, trained):
    """Seeded and deterministic: a second run reproduces the weights; it registers version 2."""
    store, first_run = trained
    again = train(tiny_config(store, "again"), tiny_dataset)
    first = load_classifier(first_run.classifier).state_dict()
    second = load_classifier(again.classifier).state_dict()
    assert all(torch.equal(first[k], second[k]) for k in first)
    assert again.run_id != first_run.run_id
    assert int(again.model_version) == int(first_run.model_version) + 1


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["loss.nmae=ce"], "key 'loss.nmae'"),
        (["loss.name=focal"], "loss.name 'focal'"),
        (["model.decoder=mlp", "loss.name=scbce"], "needs the sequential decoder"),
        (["optim.lr=abc"], "key 'optim.lr'"),
        (["optim.lr=nan"], "optim.lr \\(nan\\)"),
        (["trainer.precision=fp7"], "trainer.precision 'fp7'"),
        (["trainer.accelerator=tpu9"], "trainer.accelerator 'tpu9'"),
        (["data.train_limit=-1"], "data.train_limit must be >= 1"),
        (["trainer.threads=0"], "trainer.threads"),
        (["trainer.early_stop_patience=0"], "trainer.early_stop_patience must be >= 1"),
        (["optim.schedule=cosine"], "optim.schedule 'cosine'"),
        (["optim.plateau_factor=1.5"], "optim.plateau_factor \\(1.5\\)"),
        (["trainer.early_stop_min_delta=-0.1"], "trainer.early_stop_min_delta must be >= 0"),
        (["data.augment=rotate"], "data.augment 'rotate': expected one of"),
        (["model.positional_encoding=rope"], "model.positional_encoding 'rope': expected one of"),
        (["optim.weight_decay=-0.1"], "optim.weight_decay must be >= 0, got -0.1"),
        (["loss.label_smoothing=1.5"], "loss.label_smoothing must lie in"),
        (["trainer.checkpoint_minutes=0"], "trainer.checkpoint_minutes must be > 0 or null"),
        (["trainer.checkpoint_minutes=nan"], "trainer.checkpoint_minutes must be > 0"),
        (
            ["trainer.checkpoint_minutes=5", "data.num_workers=2"],
            "trainer.checkpoint_minutes=5.0 needs data.num_workers=0, got 2",
        ),
    ],
)
def test_bad_training_configs_are_named(overrides, message):
    """A misspelt key or bad value in a training config names the key and what was expected."""
    with pytest.raises(ConfigError, match=message):
        load_train_config(None, overrides)


@trains
def test_early_stopping_ends_a_run_whose_validation_score_is_flat(tiny_dataset, tmp_path):
    """Patience 1 with an unreachable min_delta: epoch 2 cannot improve, so epoch 3 never runs."""
    config = tiny_config(
        tmp_path,
        "early",
        "trainer.max_epochs=6",
        "trainer.early_stop_patience=1",
        "trainer.early_stop_min_delta=1.0",
    )
    result = train(config, tiny_dataset)
    assert result.epochs == 2
    history = MlflowClient(result.tracking_uri).get_metric_history(
        result.run_id, "val_macro_f1_pct"
    )
    assert len(history) == 2


@trains
def test_a_plateau_schedule_lowers_the_learning_rate_when_validation_is_flat(
    tiny_dataset, tmp_path
):
    """An unreachable threshold makes every epoch after the first flat: the rate halves each time."""
    config = tiny_config(
        tmp_path,
        "plateau",
        "trainer.max_epochs=4",
        "optim.schedule=plateau",
        "optim.plateau_patience=0",
        "optim.plateau_factor=0.5",
        "optim.plateau_threshold=1.0",
    )
    result = train(config, tiny_dataset)
    history = MlflowClient(result.tracking_uri).get_metric_history(result.run_id, "lr-Adam")
    rates = [m.value for m in sorted(history, key=lambda m: m.step)]
    # logged at each epoch's start; epoch 1 sets the best score, so epoch 2 still runs at 1e-3
    assert rates == pytest.approx([1e-3, 1e-3, 5e-4, 2.5e-4])


def test_every_shipped_model_config_loads():
    """The five Table-1 variants, with the ablations named by file."""
    from pathlib import Path

    names = {p.stem: load_train_config(p) for p in Path("configs/model").glob("*.yaml")}
    assert set(names) == {"ec_ce", "ec_cbce", "ec_scbce", "ec_minus_enc_scbce", "ec_minus_dec_cbce"}
    assert names["ec_minus_enc_scbce"].model.node_encoder == "mlp"
    assert names["ec_minus_dec_cbce"].model.decoder == "mlp"


def test_train_job_reports_a_missing_dataset_in_one_line(tmp_path):
    """jobs/train.py on a missing dataset is one error line and exit 2."""
    proc = subprocess.run(
        [sys.executable, "jobs/train.py", "--data", str(tmp_path / "none"), f"output={tmp_path}/r"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("train: error:")
    assert "no shards" in proc.stderr


@trains
def test_the_train_job_says_one_line_per_epoch_and_no_third_party_notices(tiny_dataset, tmp_path):
    """No progress bars, tips or warnings about uses rex does not make: the epochs and the result."""
    proc = subprocess.run(
        [sys.executable, "jobs/train.py", "--data", str(tiny_dataset), *TINY_MODEL,
         "trainer.max_epochs=2", f"output={tmp_path}/r", f"tracking.uri=sqlite:///{tmp_path}/m.db",
         "tracking.experiment=quiet"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    epochs = [line for line in proc.stderr.splitlines() if line.startswith("epoch ")]
    assert [line.split(":")[0] for line in epochs] == ["epoch 1/2", "epoch 2/2"]
    assert all("val macro-F1" in line and line.endswith(" s)") for line in epochs)
    for noise in ("Tip:", "it/s]", "IterableDataset", "LeafSpec", "GPU available", "CloudPickle",
                  "Creating initial MLflow database", "Restoring states"):  # fmt: skip
        assert noise not in proc.stderr + proc.stdout, noise
    assert json.loads(proc.stdout.strip().splitlines()[-1])["run_id"]


def test_a_gpu_asked_for_on_a_machine_without_one_is_refused():
    """Asking for a GPU where none is visible is refused before training."""
    config = load_train_config(None, ["trainer.accelerator=gpu"])
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    with pytest.raises(ConfigError, match="no CUDA GPU is visible"):
        config.check_hardware()


def test_cached_examples_are_the_examples_read_from_the_shards(tiny_dataset):
    """The in-memory cache yields exactly what a fresh read of the shards yields, epoch after epoch."""
    from pipeline.training.data import RouteShards

    cache: dict = {}
    fresh = list(RouteShards(tiny_dataset / "train", shuffle=True, seed=3))
    for epoch in range(2):
        cached = RouteShards(tiny_dataset / "train", shuffle=True, seed=3, cache=cache)
        cached.set_epoch(epoch)
        reference = RouteShards(tiny_dataset / "train", shuffle=True, seed=3)
        reference.set_epoch(epoch)
        ours, theirs = list(cached), list(reference)
        assert [e.tails[0].tolist() for e in ours] == [e.tails[0].tolist() for e in theirs]
        assert [e.labels[0].tolist() for e in ours] == [e.labels[0].tolist() for e in theirs]
    assert len(cache) == len(RouteShards(tiny_dataset / "train").slices)
    assert len(fresh) == 24
