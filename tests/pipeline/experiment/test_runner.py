"""The experiment job: a declared experiment runs on a real local Ray, resumes, and refuses bad files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pipeline.dataset.config import ConfigError
from pipeline.experiment.spec import load_experiment

pytestmark = [pytest.mark.ray, pytest.mark.training]

TINY = Path("configs/experiments/tiny.yaml")


def tiny_config(tmp_path: Path, **changes) -> Path:
    """The shipped tiny experiment with every output under ``tmp_path`` (and ``changes``)."""
    data = yaml.safe_load(TINY.read_text())
    data["runs"] = str(tmp_path / "runs")
    data["tracking"]["uri"] = f"sqlite:///{tmp_path}/mlflow.db"
    for name, dataset in data["datasets"].items():
        dataset["overrides"] = [o for o in dataset["overrides"] if not o.startswith("output=")]
        dataset["overrides"].append(f"output={tmp_path}/data/{name}")
    data["tables"]["tsptw8"]["out"] = str(tmp_path / "table1" / "tsptw8")
    data["sizes"]["out"] = str(tmp_path / "sizes")
    data["models"] = str(tmp_path / "models")
    data["cards"] = str(tmp_path / "cards")
    for key, value in changes.items():
        data[key] = value
    path = tmp_path / "experiment.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))  # datasets are made in file order
    return path


def run_job(config: Path, *args, timeout=900, **popen) -> subprocess.CompletedProcess:
    """``jobs/experiment.py --config CONFIG ARGS`` in a fresh interpreter."""
    return subprocess.run(
        [sys.executable, "jobs/experiment.py", "--config", str(config), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        **popen,
    )


@pytest.mark.slow
def test_tiny_experiment_runs_end_to_end_and_a_rerun_skips_every_step(tmp_path):
    """Datasets, two trainings, one table, a shipped model, a size row; complete records; a
    rerun redoes nothing. With one training allowed beside a dataset job, the second training
    starts only once the first is done or the second dataset is made."""
    config = tiny_config(tmp_path, trainings_beside_datasets=1)
    done = run_job(config)
    assert done.returncode == 0, done.stderr[-3000:]
    log = done.stderr
    first, second = (log.index(f"tsptw8/{v}: training submitted") for v in ("ec_ce", "ec_scbce"))
    first_done = log.index("tsptw8/ec_ce: done")
    last_shard = log.rindex("test shard 0")  # tsptw12's, made after tsptw8
    assert first < min(first_done, last_shard) < second
    table = (tmp_path / "table1" / "tsptw8" / "table1.md").read_text()
    for row in ("| ec_ce |", "| ec_scbce |", "| lkh |", "| exact |"):
        assert row in table
    for variant in ("ec_ce", "ec_scbce"):
        record = tmp_path / "table1" / "tsptw8" / "runs" / variant
        run = json.loads((record / "run.json").read_text())
        history = json.loads((record / "history.json").read_text())
        assert (
            [r["epoch"] for r in history["epochs"]]
            == [1, 2, 3]
            == list(range(1, run["epochs"] + 1))
        )
        assert all(
            r["train_macro_f1"] is not None and r["val_loss"] is not None for r in history["epochs"]
        )
        assert run["data_version"] == 2 and run["commit"] and run["wall_seconds"] > 0
        assert "decoder_causal" in (record / "config.yaml").read_text()
    # every training and the evaluation are children of the experiment's parent run
    from mlflow.tracking import MlflowClient

    parent = json.loads((tmp_path / "runs" / "tiny" / "parent_run.json").read_text())["run_id"]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    experiment = client.get_experiment_by_name("rex-tiny")
    children = client.search_runs(
        [experiment.experiment_id], f"tags.mlflow.parentRunId = '{parent}'"
    )
    kinds = sorted(r.data.tags.get("kind", r.data.tags.get("variant")) for r in children)
    assert kinds == ["ec_ce", "ec_scbce", "evaluation"]
    made = [*(tmp_path / "data").rglob("shard-*.tar"), *(tmp_path / "data").glob("*/README.md")]
    before = {p: p.stat().st_mtime_ns for p in made}  # shards and cards, none rewritten
    runs = {
        v: json.loads((tmp_path / "runs/tiny/tsptw8" / v / "run.json").read_text())["run_id"]
        for v in ("ec_ce", "ec_scbce")
    }
    again = run_job(config)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "rewritten from its records" in again.stderr
    assert before == {p: p.stat().st_mtime_ns for p in made}
    assert runs == {
        v: json.loads((tmp_path / "runs/tiny/tsptw8" / v / "run.json").read_text())["run_id"]
        for v in ("ec_ce", "ec_scbce")
    }
    status = json.loads(run_job(config, "--status").stdout)
    assert status["counts"] == {"done": 7}
    for name in ("tsptw8", "tsptw12"):  # each card went on record, as written beside its shards
        for file in ("README.md", "manifest_summary.json", "SHA256SUMS"):
            card = tmp_path / "cards" / name / file
            assert card.read_bytes() == (tmp_path / "data" / name / file).read_bytes()
    assert (tmp_path / "cards" / "tsptw8" / "class_ratio_train.png").is_file()
    assert "data/tsptw8: card copied to" in log
    check_shipped_model(tmp_path, runs["ec_ce"])
    check_size_rows(tmp_path, config)


def check_shipped_model(tmp_path: Path, run_id: str) -> None:
    """The table's ``ship`` variant is in the models folder, loadable by name, and passes the
    check command (its first test shard regenerated from the config, scored, compared)."""
    folder = tmp_path / "models" / "tsptw8" / "ec_ce"
    assert json.loads((folder / "model.json").read_text())["run_id"] == run_id
    done = subprocess.run(
        [sys.executable, "jobs/check_model.py", "--model", "tsptw8/ec_ce", "--shards", "1"],
        capture_output=True, text=True, timeout=300,
        env={**os.environ, "REX_MODELS": str(tmp_path / "models")},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:] + done.stdout[-2000:]
    assert not (tmp_path / "models" / "tsptw8" / "ec_scbce").exists()  # not in ship


def check_size_rows(tmp_path: Path, config: Path) -> None:
    """The N = 8 EC_ce on N = 12 routes: its record holds the macro-F1 recomputed here, and a
    row added later (with a classifier beside it, into a README section) is scored alone."""
    from pipeline.table1.evaluation import classifier_macro_f1, load_split
    from rex.model import load_classifier

    record_path = tmp_path / "sizes" / "ec_ce_on_12.json"
    record = json.loads(record_path.read_text())
    samples = load_split(tmp_path / "data" / "tsptw12" / "test", None)
    model = load_classifier(tmp_path / "runs/tiny/tsptw8/ec_ce/classifier.pt")
    assert record["classifier"]["macro_f1"] == classifier_macro_f1(model, samples)
    assert record["classifier"]["trained_customers"] == 8 and record["customers"] == 12
    own = 100 * record["classifier"]["macro_f1"]
    table = (tmp_path / "sizes" / "sizes.md").read_text()
    assert f"| TSPTW | tsptw8/ec_ce | 8 | 12 | 6 | {own:.1f} | — | — |" in table
    data = yaml.safe_load(config.read_text())
    readme = tmp_path / "README.md"
    readme.write_text("# Results\n\nkept above\n")
    data["sizes"]["readme"] = str(readme)
    data["sizes"]["rows"]["scbce_beside_ce"] = {
        "classifier": "tsptw8/ec_scbce", "dataset": "tsptw8", "beside": "tsptw8/ec_ce", "limit": 4,
    }  # fmt: skip
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    before = record_path.stat().st_mtime_ns
    again = run_job(config)
    assert again.returncode == 0, again.stderr[-3000:]
    assert record_path.stat().st_mtime_ns == before  # scored with the same classifier: kept
    added = json.loads((tmp_path / "sizes" / "scbce_beside_ce.json").read_text())
    assert added["samples"] == 4 and added["beside"]["ref"] == "tsptw8/ec_ce"
    gap = 100 * (added["classifier"]["macro_f1"] - added["beside"]["macro_f1"])
    section = readme.read_text()
    assert section.startswith("# Results\n\nkept above\n") and f"| {gap:+.1f} |" in section
    assert section.count("| TSPTW |") == 2


@pytest.mark.slow
def test_a_killed_training_worker_costs_at_most_its_epoch(tmp_path):
    """SIGKILL of the Ray worker mid-training: Ray retries it and it resumes its checkpoint."""
    config = tiny_config(
        tmp_path,
        train_overrides=[
            "trainer.max_epochs=12", "trainer.threads=1", "model.hidden=16", "model.heads=2",
            "model.feedforward=16", "optim.batch_size=4",
        ],
    )  # fmt: skip
    data = yaml.safe_load(config.read_text())
    data["tables"]["tsptw8"]["variants"] = ["ec_ce"]
    data["tables"]["tsptw8"]["baselines"] = []
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    job = subprocess.Popen(
        [sys.executable, "jobs/experiment.py", "--config", str(config)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    run_dir = tmp_path / "runs" / "tiny" / "tsptw8" / "ec_ce"
    deadline, killed_after = time.monotonic() + 600, None
    while time.monotonic() < deadline and job.poll() is None:
        history = run_dir / "history.json"
        checkpoint = run_dir / "checkpoints" / "last.ckpt"  # an epoch to resume from
        if history.exists() and checkpoint.exists() and (run_dir / "worker.pid").exists():
            epochs = len(json.loads(history.read_text())["epochs"])
            if 1 <= epochs < 10:  # mid-training, whatever the machine's speed
                os.kill(int((run_dir / "worker.pid").read_text()), signal.SIGKILL)
                killed_after = json.loads(history.read_text())["epochs"]
                break
        time.sleep(0.05)
    assert killed_after is not None, "the training was never seen between its epochs 1 and 10"
    _, err = job.communicate(timeout=900)
    assert job.returncode == 0, err[-3000:]
    run = json.loads((run_dir / "run.json").read_text())
    assert run["epochs"] == 12
    state = json.loads((run_dir / "run_state.json").read_text())
    assert state["run_id"] == run["run_id"]  # the same MLflow run went on
    from mlflow.tracking import MlflowClient

    tags = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db").get_run(run["run_id"]).data.tags
    resumed = tags["resumed_from"]
    assert resumed.endswith("last.ckpt")
    history = json.loads((run_dir / "history.json").read_text())["epochs"]
    assert [r["epoch"] for r in history] == list(range(1, 13))
    # the epochs before the one in flight were not trained again: their rows (seconds
    # included) are the ones written before the kill; at most the last one was redone
    assert history[: len(killed_after) - 1] == killed_after[:-1]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"tables": {"tsptw8": {"variants": ["ec_magic"]}}}, "unknown variant 'ec_magic'"),
        ({"variants": {"ec_ce": {"overrides": ["optim.learning=1"]}}}, "optim.learning"),
        (
            {"datasets": {"tsptw8": {"config": "configs/data/nope.yaml"}}},
            "config file 'configs/data/nope.yaml' does not exist",
        ),
        ({"tables": {"tsptw8": {"dataset": "cvrp9"}}}, "dataset 'cvrp9': not one of"),
        ({"colour": "red"}, "colour"),
        ({"trainings_beside_datasets": -1}, "trainings_beside_datasets must be >= 0"),
        (
            {"sizes": {"rows": {"ec_ce_on_12": {"classifier": "tsptw8/ec_magic"}}}},
            "'tsptw8/ec_magic': not a training of the experiment",
        ),
        (
            {"sizes": {"rows": {"ec_ce_on_12": {"dataset": "tsptw99"}}}},
            "dataset 'tsptw99': not one of the experiment's datasets",
        ),
        ({"tables": {"tsptw8": {"ship": ["ec_cbce"]}}}, "ship names 'ec_cbce', not one of"),
        (
            {"sizes": {"rows": {"ec_ce_on_12": {"beside": "shipped:tsptw20"}}}},
            "expected shipped:<table>/<variant>",
        ),
    ],
)
def test_a_bad_experiment_file_names_what_is_wrong(tmp_path, change, message):
    """Unknown variants, overrides, keys and missing configs are refused before anything runs."""
    import omegaconf

    base = omegaconf.OmegaConf.load(tiny_config(tmp_path))
    path = tmp_path / "bad.yaml"
    omegaconf.OmegaConf.save(omegaconf.OmegaConf.merge(base, change), path)
    with pytest.raises(ConfigError, match=message):
        load_experiment(path)
    done = run_job(path, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "experiment: error:" in done.stderr
    assert not (tmp_path / "runs").exists()


@pytest.mark.slow
def test_a_variant_asking_for_more_cpus_than_the_cluster_is_refused(tmp_path):
    """A training that asks for more CPUs than the cluster has: exit 2 before any step."""
    import omegaconf

    base = omegaconf.OmegaConf.load(tiny_config(tmp_path))
    path = tmp_path / "greedy.yaml"
    omegaconf.OmegaConf.save(
        omegaconf.OmegaConf.merge(base, {"variants": {"ec_ce": {"cpus": 64}}}), path
    )
    done = run_job(path, timeout=300)
    assert done.returncode == 2, done.stderr[-2000:]
    assert "asks for 64 CPU(s)" in done.stderr
    assert not (tmp_path / "data").exists()


def test_status_says_what_is_done_and_waiting_without_ray(tmp_path):
    """Before any run every step waits, each saying for what; the JSON names every step."""
    done = run_job(tiny_config(tmp_path), "--status", timeout=120)
    assert done.returncode == 0, done.stderr
    status = json.loads(done.stdout)
    assert status["datasets"]["tsptw8"] == {"state": "waiting", "shards": 0, "of": 7}
    assert status["datasets"]["tsptw12"]["reason"] == (
        "waiting for tsptw8 (one dataset at a time, in order)"
    )
    waits_for_data = {
        "state": "waiting",
        "reason": "waiting for its dataset tsptw8 (waiting, 0 of 7 shards)",
    }
    assert status["trainings"] == {
        "tsptw8/ec_ce": waits_for_data,
        "tsptw8/ec_scbce": waits_for_data,
    }
    assert status["tables"]["tsptw8"]["reason"] == "waiting for 2 of 2 trainings (ec_ce, ec_scbce)"
    assert status["shipped"] == {
        "tsptw8/ec_ce": {"state": "waiting", "reason": "waiting for the training tsptw8/ec_ce"}
    }
    assert status["sizes"] == {
        "ec_ce_on_12": {"state": "waiting", "reason": "waiting for the training tsptw8/ec_ce"}
    }


def test_table1_n20_rebuilds_every_committed_table_byte_identical(tmp_path):
    """The N = 20 experiment rewrites every committed table from its records, unchanged."""
    import shutil

    shutil.copytree("results/table1", tmp_path / "results" / "table1")
    shutil.copytree("configs", tmp_path / "configs")
    done = subprocess.run(
        [sys.executable, str(Path("jobs/experiment.py").resolve()), "--config",
         "configs/experiments/table1-n20.yaml", "tracking.uri=off"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert "rewritten from its records" in done.stderr
    for committed in sorted(Path("results/table1").rglob("*")):
        if committed.is_file():
            rebuilt = tmp_path / committed
            assert rebuilt.read_bytes() == committed.read_bytes(), f"{committed} changed"
    assert not (tmp_path / "data").exists()  # no dataset was needed


@pytest.mark.slow
def test_a_dataset_that_fails_its_audit_fails_its_tables_and_the_rest_go_on(tmp_path):
    """A second dataset whose labels cannot pass the audit stops early; its table and
    training fail with the reason, the first table is made, and the job exits non-zero."""
    from tests.pipeline.dataset.test_audit_gate import WEAK

    config = tiny_config(tmp_path)
    data = yaml.safe_load(config.read_text())
    data["datasets"]["weak"] = {
        "config": "configs/data/tsptw20.yaml",
        "overrides": [*WEAK, f"output={tmp_path}/data/weak"],
    }
    data["tables"]["tsptw8"]["variants"] = ["ec_ce"]
    data["tables"]["weak"] = {
        "dataset": "weak",
        "variants": ["ec_ce"],
        "baselines": ["lkh"],
        "baseline_limit": 4,
        "out": str(tmp_path / "table1" / "weak"),
    }
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    done = run_job(config)
    assert done.returncode != 0
    assert "weak: FAILED: labels agree with the audit on" in done.stderr
    assert "weak/ec_ce: its dataset weak failed" in done.stderr
    # the closing error keeps the dataset's own reason beside its table's (they share a name)
    closing = done.stderr.strip().splitlines()[-1]
    assert "data/weak: labels agree with the audit on" in closing, closing
    assert "table/weak: its dataset weak failed" in closing, closing
    assert (tmp_path / "table1" / "tsptw8" / "table1.md").exists()
    assert not (tmp_path / "table1" / "weak" / "table1.md").exists()
    assert not (tmp_path / "runs" / "tiny" / "weak" / "ec_ce").exists()  # never trained
    status = json.loads(run_job(config, "--status", timeout=120).stdout)
    assert status["datasets"]["weak"]["state"] == "failed"
    assert "would fail its audit" in status["datasets"]["weak"]["reason"]
    assert status["datasets"]["tsptw8"]["state"] == "done"
    assert status["trainings"]["weak/ec_ce"]["reason"] == "its dataset weak failed"


@pytest.mark.mlflow
def test_a_parent_run_missing_from_the_store_is_replaced_not_reused(tmp_path, capsys):
    """A kept parent id that the experiment's store does not hold (the store was removed or
    moved) gets a new parent run there; one the store holds is reused."""
    from mlflow.tracking import MlflowClient

    from pipeline.experiment.runner import parent_run
    from pipeline.experiment.status import experiment_dir

    config = tiny_config(tmp_path)
    first = parent_run(load_experiment(config))
    assert parent_run(load_experiment(config)) == first  # kept and reused
    moved = f"sqlite:///{tmp_path}/new-store.db"  # the experiment dir keeps the old id
    second = parent_run(load_experiment(config, [f"tracking.uri={moved}"]))
    assert second != first and "is not in" in capsys.readouterr().err
    kept = json.loads((experiment_dir(load_experiment(config)) / "parent_run.json").read_text())
    assert kept["run_id"] == second and MlflowClient(moved).get_run(second)


def test_a_resumed_experiment_keeps_a_current_card_and_rewrites_a_stale_one(tmp_path):
    """A made dataset's card is written once across reruns, and again once a split file changes."""
    from types import SimpleNamespace

    from pipeline.experiment.runner import _write_card
    from tests.pipeline.dataset.test_card import TINY as TINY_DATA
    from tests.pipeline.dataset.test_provenance import make_all

    config = make_all(["problem=tsptw", *TINY_DATA], tmp_path / "d")
    step = SimpleNamespace(config=config, name="tsptw20", key="data/tsptw20")
    lines: list[str] = []
    say = SimpleNamespace(line=lines.append)
    card = tmp_path / "d" / "README.md"
    _write_card(step, say, str(tmp_path / "cards"))
    written = card.stat().st_mtime_ns
    time.sleep(0.01)  # a rewrite would show in the modification time
    _write_card(step, say, str(tmp_path / "cards"))
    assert card.stat().st_mtime_ns == written
    manifest = tmp_path / "d" / "train" / "manifest.json"
    manifest.write_bytes(manifest.read_bytes())  # rewritten as a resumed shard would
    _write_card(step, say, str(tmp_path / "cards"))
    assert card.stat().st_mtime_ns > written
    assert (tmp_path / "cards" / "tsptw20" / "README.md").read_bytes() == card.read_bytes()


@pytest.mark.slow
def test_a_dataset_another_job_is_writing_is_waited_for_then_made(tmp_path):
    """Another job holds the second dataset's output: the experiment says so once, naming its
    pid, writes the first dataset's table meanwhile, and makes the second once it lets go."""
    config = tiny_config(tmp_path)
    data = yaml.safe_load(config.read_text())
    del data["sizes"]
    table = tmp_path / "table1" / "tsptw8" / "table1.md"
    data["tables"] = {
        name: {
            "dataset": name,
            "variants": [],
            "baselines": ["exact"],
            "baseline_limit": 2,
            "out": str(tmp_path / "table1" / name),
        }
        for name in ("tsptw8", "tsptw12")
    }
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    # the other job holds tsptw12's output until tsptw8's table is written, and 2 s more
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_UNTIL_FILE, str(tmp_path / "data" / "tsptw12"), str(table)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        done = run_job(config)
        seen = holder.stdout.readline().strip()
    finally:
        holder.wait(timeout=400)
    assert done.returncode == 0, done.stderr[-3000:]
    said = f"being made by another job (pid {holder.pid}); waiting for it to finish"
    assert done.stderr.count(said) == 1
    assert seen == "seen", "the table was not written while the later dataset waited"
    assert done.stderr.index("table/tsptw8: done") < done.stderr.index("data/tsptw12: card")
    assert (tmp_path / "data" / "tsptw12" / "README.md").exists()  # made here, after the wait


HOLD_UNTIL_FILE = """import sys, time
from pathlib import Path
from pipeline.dataset.make import output_lock
output, wanted = sys.argv[1], Path(sys.argv[2])
with output_lock(output):
    print("held", flush=True)
    deadline = time.time() + 300
    while time.time() < deadline and not wanted.exists():
        time.sleep(0.2)
    print("seen" if wanted.exists() else "not seen", flush=True)
    time.sleep(2)
"""
