"""Every reader refuses a dataset root that mixes configs; oversized configs are refused up front."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.dataset.config import ConfigError, load_config
from pipeline.dataset.shards import MANIFEST, ShardError
from tests.pipeline.conftest import TINY


def rex(*args) -> subprocess.CompletedProcess:
    """The ``rex`` command in a fresh interpreter."""
    return subprocess.run(
        [sys.executable, "-m", "rex.cli", *args], capture_output=True, text=True, timeout=300
    )


def copy_dataset(tiny_dataset, tmp_path) -> Path:
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    return root


def test_stats_refuses_a_split_whose_shards_mix_configs(tiny_dataset, tmp_path):
    """``rex data stats`` refuses, as ``rex data verify`` does, a manifest of two config hashes."""
    root = copy_dataset(tiny_dataset, tmp_path)
    manifest = root / "train" / MANIFEST
    data = json.loads(manifest.read_text())
    data["shards"][0]["config_hash"] = "0123456789abcdef"
    manifest.write_text(json.dumps(data))
    for command in ("stats", "verify"):
        done = rex("data", command, str(root / "train"))
        assert done.returncode == 2, (command, done.stderr)
        assert "0123456789abcdef" in done.stderr and done.stderr.count("\n") == 1


def test_a_split_copied_in_from_another_config_is_refused_by_every_reader(tiny_dataset, tmp_path):
    """A val/ made by another config beside train/test/cf: verify, stats and training refuse."""
    root = copy_dataset(tiny_dataset, tmp_path)
    manifest = root / "val" / MANIFEST
    data = json.loads(manifest.read_text())
    for entry in data["shards"]:
        entry["config_hash"] = "fedcba9876543210"  # as a val/ of another config would say
    manifest.write_text(json.dumps(data))
    for command in ("stats", "verify"):
        done = rex("data", command, str(root))
        assert done.returncode == 2, (command, done.stderr)
        assert "val: fedcba9876543210" in done.stderr
    from tests.pipeline.conftest import train_tiny

    with pytest.raises(ShardError, match="mixes shards of 2 configs"):
        train_tiny(root, tmp_path / "runs")
    assert not (tmp_path / "runs" / "run").exists()  # refused before the run directory


def test_a_size_no_instance_can_have_is_refused_before_anything_is_made(tmp_path):
    """``customers=20000``: the config is refused, no directory, no lock, no traceback."""
    with pytest.raises(ConfigError, match=r"customers=20000: .* at most 10000 customers"):
        load_config(None, [*TINY, "customers=20000"])
    done = subprocess.run(
        [sys.executable, "jobs/make_dataset.py", "--no-ray", "customers=20000", f"output={tmp_path}/d"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert not (tmp_path / "d").exists()
