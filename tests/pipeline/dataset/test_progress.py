"""Dataset progress: shards and instances made per split, and the worker-hours left."""

from __future__ import annotations

import io
import json
import os
import shutil

import pytest

from pipeline.dataset.config import ConfigError, load_config, save_config, saved_config
from pipeline.dataset.make import make_dataset
from pipeline.dataset.progress import dataset_progress
from pipeline.dataset.samples import make_shard, read_timings, save_shard
from pipeline.dataset.shards import shard_name
from rex.cli import main
from tests.pipeline.conftest import SMALL_TSPTW8

SMALL = SMALL_TSPTW8


def test_a_new_output_has_nothing_made_and_no_rate(tmp_path):
    """Before the first shard every split is empty and no time is guessed."""
    progress = dataset_progress(load_config(None, [*SMALL, f"output={tmp_path}"]))
    assert (progress.shards_made, progress.shards) == (0, 5)
    assert [s.split for s in progress.splits] == ["train", "val", "test", "cf"]
    assert progress.seconds_per_instance is None and progress.worker_hours_left is None
    assert progress.line() == "0 of 5 shards made; no rate measured yet"


@pytest.fixture(scope="module")
def one_shard_made(tmp_path_factory):
    root = tmp_path_factory.mktemp("progress")
    config = load_config(None, [*SMALL, f"output={root}"])
    save_shard(config, make_shard(config, "train", 0))
    # the sidecar of a shard interrupted before the manifest listed it
    orphan = root / "train" / f"{shard_name(1)}.timings.json"
    orphan.write_text(json.dumps([{"key": "x", "solve_seconds": 99.0, "annotate_seconds": 1.0}]))
    return config


def test_made_shards_count_and_their_measured_rate_prices_the_rest(one_shard_made):
    """One train shard made: its samples' mean seconds price the 8 instances left."""
    progress = dataset_progress(one_shard_made)
    train = progress.splits[0]
    assert (train.shards_made, train.instances_made, train.instances_left) == (1, 2, 2)
    listed = read_timings(one_shard_made.output + "/train")
    made = [t for t in listed if t.key != "x"]  # the orphan sidecar is not the shard's
    rate = sum(t.solve_seconds + t.annotate_seconds for t in made) / len(made)
    assert train.seconds_per_instance == pytest.approx(rate)
    assert progress.seconds_per_instance == pytest.approx(rate)
    assert progress.worker_hours_left == pytest.approx(8 * rate / 3600)
    assert progress.line().startswith("1 of 5 shards made; 8 instances left, about ")


def test_a_shard_that_records_its_making_time_prices_the_rest_by_it(tmp_path):
    """The manifest's making seconds (audit and writing included) beat the samples' own times."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    save_shard(config, make_shard(config, "train", 0), seconds=12.0)
    progress = dataset_progress(config)
    assert progress.splits[0].seconds_per_instance == pytest.approx(6.0)  # 12 s, 2 instances
    assert progress.worker_hours_left == pytest.approx(8 * 6.0 / 3600)


def test_shards_written_lately_give_the_pace_and_the_wall_time_left(tmp_path):
    """Three of five shards just written: the experiment status's own pace and ETA for the
    two left; a new output, none."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    for index in range(2):
        save_shard(config, make_shard(config, "train", index), seconds=1.0)
    save_shard(config, make_shard(config, "val", 0), seconds=1.0)
    progress = dataset_progress(config)
    assert progress.eta is not None and progress.eta["shards_per_hour"] > 0
    hours = 2 / progress.eta["shards_per_hour"]  # the two shards left at that pace
    assert progress.eta["eta_seconds"] == pytest.approx(3600 * hours, rel=0.05, abs=1)
    summary = progress.as_dict()
    assert summary["eta_seconds"] == progress.eta["eta_seconds"]
    assert dataset_progress(load_config(None, [*SMALL, f"output={tmp_path / 'new'}"])).eta is None


def test_a_running_job_is_paced_by_its_own_shards_not_those_before_its_restart(tmp_path):
    """Two shards ten minutes old, then a job takes the lock and writes three: the pace is
    the new job's alone; without the lock, the ten idle minutes count."""
    import time

    from pipeline.dataset.make import lock_held_since, output_lock

    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    for index, age in ((0, 600), (1, 590)):
        save_shard(config, make_shard(config, "train", index), seconds=1.0)
        written = time.time() - age
        os.utime(tmp_path / "train" / shard_name(index), (written, written))
    assert lock_held_since(tmp_path) is None
    with output_lock(tmp_path):
        started = lock_held_since(tmp_path)
        assert started is not None and abs(started - time.time()) < 60
        for split in ("val", "test", "cf"):
            save_shard(config, make_shard(config, split, 0), seconds=1.0)
        running = dataset_progress(config).eta
    idle_counted = dataset_progress(config).eta  # the lock let go: every recent shard counts
    assert running is not None and idle_counted is not None
    assert idle_counted["shards_per_hour"] < 40  # 4 gaps over 600 s: 24 an hour
    assert running["shards_per_hour"] > 10 * idle_counted["shards_per_hour"]


def test_rex_data_progress_prints_the_summary_of_a_config(one_shard_made, capsys):
    """The command takes the job's config and overrides and prints JSON per split."""
    args = ["data", "progress", *SMALL, f"output={one_shard_made.output}"]
    assert main([*args[:2], "--config", "configs/data/tsptw20.yaml", *args[2:]]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["output"] == one_shard_made.output
    assert (out["shards_made"], out["shards"]) == (1, 5)
    assert out["splits"]["train"]["instances_made"] == 2
    assert out["splits"]["val"]["seconds_per_instance"] is None
    assert out["worker_hours_left"] is not None


def test_rex_data_progress_line_gives_the_eta_and_who_makes_it(tmp_path, capsys):
    """--line: one line with the shards made, the ETA at the recent pace, and no job holding
    the lock; before three shards came lately there is no ETA to give."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    save_shard(config, make_shard(config, "train", 0), seconds=1.0)
    args = ["data", "progress", "--line", "--config", "configs/data/tsptw20.yaml", *SMALL,
            f"output={tmp_path}"]  # fmt: skip
    assert main(args) == 0
    first = capsys.readouterr().out.strip()
    assert first.startswith(f"{tmp_path}: 1 of 5 shards made; 8 instances left, about ")
    assert "ETA" not in first and first.endswith("; no job is making it")
    save_shard(config, make_shard(config, "train", 1), seconds=1.0)
    save_shard(config, make_shard(config, "val", 0), seconds=1.0)
    assert main(args) == 0
    assert " shards/h lately: ETA " in capsys.readouterr().out


def test_rex_data_progress_names_a_bad_override(tmp_path, capsys):
    """A key the dataset config does not have is an error in one line."""
    args = ["data", "progress", "--config", "configs/data/tsptw20.yaml", "splits.nope=3"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "nope" in err and err.count("\n") == 1


def test_a_dataset_job_records_its_config_and_progress_reads_the_directory_alone(tmp_path, capsys):
    """The job writes config.yaml into its output; ``rex data progress DIR`` needs nothing else,
    and a moved directory is read where it now is."""
    config = load_config(None, [*SMALL, f"output={tmp_path / 'made'}"])
    make_dataset(config, use_ray=False, progress=io.StringIO())
    assert saved_config(config.output) == config
    moved = tmp_path / "moved"
    shutil.move(config.output, moved)
    assert main(["data", "progress", str(moved)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["output"] == str(moved)
    assert (out["shards_made"], out["shards"]) == (5, 5)
    assert out["worker_hours_left"] == 0
    assert out["being_made_by"] is None  # the job has ended


def test_rex_data_progress_names_the_job_making_the_dataset_now(tmp_path, capsys):
    """While a job holds the output, progress gives its pid; once it lets go, null."""
    from pipeline.dataset.make import output_lock

    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    with output_lock(tmp_path):
        save_config(config)
        assert main(["data", "progress", str(tmp_path)]) == 0
        held = json.loads(capsys.readouterr().out)
    assert held["being_made_by"] == os.getpid()
    assert main(["data", "progress", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["being_made_by"] is None


def test_rex_data_progress_of_a_directory_without_a_saved_config_says_what_to_give(
    tmp_path, capsys
):
    """A folder no job recorded a config in is one line naming it, config.yaml and --config."""
    assert main(["data", "progress", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and "config.yaml" in err and "--config" in err
    assert err.count("\n") == 1


def test_rex_data_progress_without_a_directory_or_config_says_what_it_takes(capsys):
    """Overrides without --config are not a directory: one line saying both forms."""
    assert main(["data", "progress", "splits.train=3"]) == 2
    err = capsys.readouterr().err
    assert "splits.train=3" in err and "--config" in err and err.count("\n") == 1


def test_a_job_refused_for_another_config_leaves_the_recorded_config_as_it_was(tmp_path):
    """A second job with another seed into the same output is refused; config.yaml keeps the first."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    make_dataset(config, use_ray=False, progress=io.StringIO())
    other = load_config(None, [*SMALL, "seed=99", f"output={tmp_path}"])
    with pytest.raises(ConfigError, match="holds shards of config hash"):
        make_dataset(other, use_ray=False, progress=io.StringIO())
    assert saved_config(tmp_path).seed == config.seed
