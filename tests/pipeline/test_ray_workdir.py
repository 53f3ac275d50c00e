"""Jobs refuse to write into Ray's temporary copy of their working directory, and --root fixes it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from pipeline.ray_workdir import in_directory, ray_working_copy

REPO = Path(__file__).resolve().parents[2]


def ray_copy(tmp_path: Path) -> Path:
    """A folder laid out as Ray unpacks a job's --working-dir (nothing of Ray's in it)."""
    copy = tmp_path / "session_1" / "runtime_resources" / "working_dir_files" / "_ray_pkg_abc"
    (copy / "jobs").mkdir(parents=True)
    return copy


def run(script: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python <repo>/jobs/<script> ARGS`` started in ``cwd``."""
    return subprocess.run(
        [sys.executable, str(REPO / "jobs" / script), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )


def test_a_folder_inside_a_ray_copy_names_the_copy_and_others_none(tmp_path):
    """ray_working_copy gives the unpacked package's root from any folder below it, else None."""
    copy = ray_copy(tmp_path)
    assert ray_working_copy(copy / "jobs") == copy.resolve()
    assert ray_working_copy(copy) == copy.resolve()
    assert ray_working_copy(tmp_path) is None
    assert ray_working_copy(tmp_path / "session_1" / "runtime_resources") is None


def test_in_directory_runs_the_function_in_its_root(tmp_path):
    """A function wrapped by in_directory sees the root as its current directory."""
    here = os.getcwd()
    try:
        assert in_directory(tmp_path, os.getcwd)() == str(tmp_path)
        assert in_directory(tmp_path, len)([1, 2]) == 2
    finally:
        os.chdir(here)


def test_an_experiment_in_a_ray_copy_without_root_is_refused_in_one_line(tmp_path):
    """jobs/experiment.py in a Ray copy and no --root: exit 2, naming the copy and --root."""
    copy = ray_copy(tmp_path)
    done = run("experiment.py", "--config", str(REPO / "configs/experiments/tiny.yaml"), cwd=copy)
    assert done.returncode == 2, done.stderr[-2000:]
    (line,) = done.stderr.strip().splitlines()
    assert str(copy.resolve()) in line and "--root" in line


def test_root_resolves_the_experiment_and_its_configs_from_elsewhere(tmp_path):
    """--root REPO from a Ray copy: the config path and the configs it names are read there."""
    copy = ray_copy(tmp_path)
    done = run(
        "experiment.py", "--config", "configs/experiments/tiny.yaml", "--status",
        "--root", str(REPO), cwd=copy,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    status = json.loads(done.stdout)
    assert status["experiment"] == "tiny" and "tsptw8" in status["datasets"]
    done = run("experiment.py", "--config", "x.yaml", "--root", str(tmp_path / "none"), cwd=copy)
    assert done.returncode == 2 and "--root" in done.stderr and "not a directory" in done.stderr


def test_a_dataset_job_in_a_ray_copy_needs_an_absolute_output(tmp_path):
    """jobs/make_dataset.py in a Ray copy with a relative output: exit 2, saying how to fix it."""
    copy = ray_copy(tmp_path)
    done = run("make_dataset.py", "--no-ray", "problem=tsptw", "output=data/t", cwd=copy)
    assert done.returncode == 2, done.stderr[-2000:]
    assert "output=data/t would be written into Ray's temporary copy" in done.stderr
    assert "output=$PWD/data/t" in done.stderr
    assert not (copy / "data").exists()
