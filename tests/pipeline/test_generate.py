"""Dataset generation: configs fail loudly, shards are deterministic, reruns resume."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.config import ConfigError, load_config
from pipeline.generate import instance_seeds, make_shard, missing_shards, save_shard
from pipeline.shards import iter_dataset, read_manifest, shard_name, verify

SMALL = [
    "problem=cvrp",
    "customers=8",
    "splits.train=6",
    "splits.val=2",
    "splits.test=2",
    "splits.cf=2",
    "shard_size=3",
    "route_solver.options.solution_limit=30",
]


@pytest.mark.parametrize("path", sorted(Path("configs/data").glob("*.yaml")))
def test_shipped_configs_load(path):
    config = load_config(path)
    assert config.splits.train == 128000 and config.problem in path.stem


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["problem=tsptw", "splits.trian=3"], "key 'splits.trian'"),
        (["problem=vrp"], "problem='vrp': expected one of"),
        (["problem=tsptw", "customers=abc"], "key 'customers'"),
        (["problem=tsptw", "splits.cf=500"], "splits.cf=500: at most splits.test=100"),
        (["problem=tsptw", "annotator=magic"], "annotator='magic'"),
        (["problem=tsptw", "route_solver.name=gurobi"], "route_solver.name='gurobi'"),
        ([], "problem"),
    ],
)
def test_bad_config_names_the_key(overrides, message):
    with pytest.raises(ConfigError, match=message):
        load_config(None, overrides)


def test_seeds_are_contiguous_over_splits():
    config = load_config(None, SMALL)
    assert instance_seeds(config, "train", 1) == [1237, 1238, 1239]
    assert instance_seeds(config, "val", 0) == [1240, 1241]
    assert instance_seeds(config, "test", 0) == [1242, 1243]


def test_shards_are_pure_functions_of_config_and_index(tmp_path):
    config = load_config(None, [*SMALL, f"output={tmp_path}/a"])
    other = load_config(None, [*SMALL, f"output={tmp_path}/b"])
    for split, index in reversed(missing_shards(config)):  # a different order than `a`
        save_shard(other, make_shard(other, split, index))
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index))
    for split in ("train", "val", "test", "cf"):
        a, b = read_manifest(tmp_path / "a" / split), read_manifest(tmp_path / "b" / split)
        assert {k: v.sha256 for k, v in a.items()} == {k: v.sha256 for k, v in b.items()}
        assert verify(tmp_path / "a" / split).ok
    assert sum(1 for _ in iter_dataset(tmp_path / "a" / "train")) == 6
    cf = list(iter_dataset(tmp_path / "a" / "cf"))
    assert len(cf) == 2 and all("question" in s.meta for s in cf)


@pytest.mark.slow
def test_main_job_resumes_and_recomputes_only_missing_shards(tmp_path):
    out = tmp_path / "ds"
    command = [sys.executable, "jobs/annotate.py", "--no-ray", *SMALL, f"output={out}"]
    first = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert first["shards_made"] == 5 and all(first["verified"].values())
    kept = (out / "train" / shard_name(0)).read_bytes()
    victim = out / "train" / shard_name(1)
    original = victim.read_bytes()
    victim.unlink()  # as if the driver died before this shard was complete ...
    manifest = json.loads((out / "train" / "manifest.json").read_text())
    manifest["shards"] = [e for e in manifest["shards"] if e["name"] != shard_name(1)]
    (out / "train" / "manifest.json").write_text(json.dumps(manifest))  # ... and listed
    second = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert second["shards_made"] == 1 and all(second["verified"].values())
    card = (out / "README.md").read_text()  # the dataset card counts what is there
    assert (
        "| train | 2 | 6 |" in card
        and "capacity" in card
        and (out / "class_ratio_train.png").exists()
    )
    assert victim.read_bytes() == original and (out / "train" / shard_name(0)).read_bytes() == kept


@pytest.mark.slow
def test_a_killed_driver_resumes_without_loss_or_duplicates(tmp_path):
    """SIGKILL the job after its first shard; the rerun completes the exact counts."""
    import signal
    import time

    out = tmp_path / "ds"
    overrides = [*SMALL, "splits.train=12", "shard_size=2", f"output={out}"]
    command = [sys.executable, "jobs/annotate.py", "--no-ray", *overrides]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not read_manifest(out / "train"):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    made_before = len(read_manifest(out / "train"))
    assert 1 <= made_before < 6  # killed part-way
    rerun = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert rerun["shards_made"] == 9 - made_before and all(rerun["verified"].values())
    keys = [s.key for s in iter_dataset(out / "train")]
    assert len(keys) == 12 and len(set(keys)) == 12
