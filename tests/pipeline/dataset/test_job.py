"""The dataset job's one shard loop, in process: progress, locking, bad options, the audit gate."""

from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

from pipeline.dataset import make as ray_driver
from pipeline.dataset.card import audit_failure
from pipeline.dataset.config import ConfigError, load_config
from pipeline.dataset.make import OutputBusy, make_dataset, output_lock
from pipeline.dataset.samples import make_shard, missing_shards, save_shard
from pipeline.dataset.shards import read_manifest, verify
from tests.pipeline.conftest import SMALL_TSPTW8, default_sigint, pid_alive

SMALL = SMALL_TSPTW8


def test_in_process_run_reports_shards_in_flight(tmp_path, monkeypatch):
    """Progress of a shard in flight (done/total, rate, ETA) is printed while it is made."""
    monkeypatch.setattr(ray_driver, "PROGRESS_SECONDS", 0.0)
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    log = io.StringIO()
    summary = make_dataset(config, use_ray=False, progress=log)
    assert summary.shards == 5 and summary.instances == 10
    text = log.getvalue()
    assert "in flight: train shard 0: 1/2" in text and "inst/s, ETA" in text
    assert "[5/5] cf shard 0" in text
    assert all(verify(tmp_path / s).ok for s in ("train", "val", "test", "cf"))


def test_the_shard_line_gives_the_eta_in_hours_or_minutes():
    """A job hours from done says so in hours, not as a count of seconds."""
    from pipeline.dataset.samples import ShardResult

    result = ShardResult("train", 7, samples=[], rejected=[])
    line = ray_driver.progress_line(4, 1000, result, instances=400, elapsed=120.0)
    assert line == "[4/1000] train shard 7: 0 samples, 0 rejected | 3.33 inst/s, ETA 8.3 h"


def test_a_second_job_on_the_same_output_is_refused(tmp_path):
    """A second job on an output another job is writing is refused, naming that job's pid."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    with (
        output_lock(tmp_path),
        pytest.raises(OutputBusy, match=r"another job .* is writing") as busy,
    ):
        make_dataset(config, use_ray=False)
    assert busy.value.pid == os.getpid() and f"(pid {os.getpid()})" in str(busy.value)


def test_a_job_told_to_wait_takes_over_what_the_other_job_made(tmp_path):
    """With ``wait``, a second job waits while the first holds the output (saying so once), then
    finds the dataset made and makes nothing: two experiments share a dataset."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    holding, release = threading.Event(), threading.Event()

    def first_job():
        with output_lock(tmp_path):
            holding.set()
            for split, index in missing_shards(config):
                save_shard(config, make_shard(config, split, index))
            release.wait(timeout=60)

    first = threading.Thread(target=first_job)
    first.start()
    holding.wait(timeout=60)
    said = io.StringIO()
    threading.Timer(0.5, release.set).start()
    summary = make_dataset(config, use_ray=False, wait=0.05, progress=said)
    first.join()
    assert said.getvalue().count(f"being made by another job (pid {os.getpid()})") == 1
    assert (summary.shards, summary.instances) == (0, 0)
    assert not missing_shards(config)


def test_the_lock_holder_is_read_from_the_kernel_not_from_the_file(tmp_path):
    """The pid holding the output's lock while it is held; None once let go, though the
    file still holds that pid."""
    from pipeline.dataset.make import lock_holder

    assert lock_holder(tmp_path) is None  # no lock file yet
    with output_lock(tmp_path):
        assert lock_holder(tmp_path) == os.getpid()
    assert (tmp_path / ".lock").read_text().strip() == str(os.getpid())
    assert lock_holder(tmp_path) is None


@pytest.mark.parametrize("workers", [0, -3])
def test_worker_count_must_be_positive(tmp_path, workers):
    """A worker count below 1 is refused with its value."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    with pytest.raises(ConfigError, match=f"workers={workers}"):
        make_dataset(config, workers=workers)


def run_job(*args):
    return subprocess.run(
        [sys.executable, "jobs/make_dataset.py", *args], capture_output=True, text=True, timeout=300
    )


def test_a_bad_solver_option_fails_on_the_driver_in_one_line(tmp_path):
    """Exit 2, one line naming the option, and no worker (no Ray) started."""
    done = run_job(*SMALL, "route_solver.options.foo=1", f"output={tmp_path}")
    assert done.returncode == 2
    lines = [x for x in done.stderr.splitlines() if x.startswith("make_dataset:")]
    assert len(lines) == 1 and "foo" in lines[0]
    assert "Traceback" not in done.stderr and "Ray" not in done.stderr


def test_the_job_reports_label_agreement_and_passes_the_gate(tmp_path):
    """The job prints the labels' agreement with the audit and passes its gate."""
    done = run_job(
        *SMALL,
        "annotator=lkh",
        "audit.min_routes=0",
        "audit.fraction=1.0",
        f"output={tmp_path}",
        "--no-ray",
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout.splitlines()[-1])
    assert 0.995 <= summary["label_agreement"] <= 1.0
    card = (tmp_path / "README.md").read_text()
    assert "Annotator: lkh (fast): TSP compared problems by lkh (runs=1, max_trials=10" in card
    assert "TSPTW by" not in card  # a TSPTW edge is compared with the TSP alone


def test_the_audit_gate_fails_below_the_threshold(tmp_path):
    """Disagreeing audit counts (manifest edited as a bad annotator would leave it) fail the gate."""
    config = load_config(
        None,
        [*SMALL, "annotator=lkh", "audit.min_routes=0", "audit.fraction=1.0", f"output={tmp_path}"],
    )
    make_dataset(config, use_ray=False, progress=io.StringIO())
    assert audit_failure(config) is None
    path = tmp_path / "train" / "manifest.json"
    manifest = json.loads(path.read_text())
    for entry in manifest["shards"]:
        (a, b), (c, d) = entry["audit"]["confusion"]
        entry["audit"]["confusion"] = [[0, a + b], [c + d, 0]]  # every edge the other class
    path.write_text(json.dumps(manifest))
    message = audit_failure(config)
    assert message is not None and "below audit.min_agreement=99.50 %" in message


def test_labels_between_the_gate_and_the_goal_pass_and_the_card_says_the_goal_was_missed(
    tmp_path,
):
    """One disagreeing edge in ten: above a 0.8 gate, below a 0.995 goal, said with its note."""
    from pipeline.dataset.card import goal_shortfall, write_card

    note = "the compared problems are solved heuristically on both sides"
    goal = ["audit.min_agreement=0.8", "audit.goal=0.995", f"audit.goal_note={note}"]
    config = load_config(
        None,
        [
            *SMALL,
            "annotator=lkh",
            "audit.min_routes=0",
            "audit.fraction=1.0",
            *goal,
            f"output={tmp_path}",
        ],
    )
    make_dataset(config, use_ray=False, progress=io.StringIO())
    assert goal_shortfall(config) is None  # the lkh labels meet the goal as made
    path = tmp_path / "train" / "manifest.json"
    manifest = json.loads(path.read_text())
    for entry in manifest["shards"]:
        confusion = entry["audit"]["confusion"]
        # a tenth of the shard's edges, from the fullest diagonal cell into the next class
        big = max(range(len(confusion)), key=lambda c: confusion[c][c])
        moved = min(sum(map(sum, confusion)) // 10 or 1, confusion[big][big])
        confusion[big][big] -= moved
        confusion[big][(big + 1) % len(confusion)] += moved
    path.write_text(json.dumps(manifest))
    assert audit_failure(config) is None
    shortfall = goal_shortfall(config)
    assert shortfall is not None and "below audit.goal=99.50 %" in shortfall and note in shortfall
    card = write_card(config).read_text()
    assert "passes the threshold 80.00 %. **Below its goal of 99.50 %**" in card
    assert note in card


def test_a_full_disk_is_one_line_and_leaves_no_partial_shard(tmp_path):
    """ENOSPC while a shard is written (its temporary file is /dev/full): a clear error, no .tmp."""
    from pipeline.dataset.samples import make_shard
    from pipeline.dataset.shards import ShardError, shard_name, write_shard

    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    result = make_shard(config, "val", 0)
    (tmp_path / "val").mkdir()
    tmp = tmp_path / "val" / f".{shard_name(0)}.tmp"
    tmp.symlink_to("/dev/full")
    with pytest.raises(ShardError, match="No space left on device"):
        write_shard(tmp_path / "val", 0, result.samples, config.hash())
    assert not tmp.exists() and not tmp.is_symlink()
    assert not (tmp_path / "val" / shard_name(0)).exists()


def test_an_output_that_cannot_be_written_is_one_line(tmp_path):
    """An output that cannot be written is one line and exit 2, no traceback."""
    (tmp_path / "a-file").write_text("not a directory")
    done = run_job(*SMALL, f"output={tmp_path}/a-file/dataset", "--no-ray")
    assert done.returncode == 2 and "cannot be written" in done.stderr
    assert "Traceback" not in done.stderr


def _stop_after_first_shard(signum, *args):
    """Run the job, send ``signum`` once its first shard is saved.

    Returns (returncode, stderr, the job's child processes when it was signalled).
    """
    from pipeline.ray_watchdog import descendants

    proc = subprocess.Popen(
        [sys.executable, "jobs/make_dataset.py", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,  # as in a terminal, also where this suite ignores SIGINT
    )
    lines, children = [], []
    for line in proc.stderr:
        lines.append(line)
        if line.startswith("[1/"):
            children = descendants(proc.pid)
            proc.send_signal(signum)
            break
    lines.extend(proc.stderr)
    return proc.wait(timeout=120), "".join(lines), children


@pytest.mark.slow
@pytest.mark.parametrize(
    ("signum", "code", "said", "ray"),
    [
        (signal.SIGINT, 130, "interrupted (Ctrl-C)", False),
        (signal.SIGTERM, 143, "stopped by SIGTERM", True),
    ],
)
def test_a_stopped_job_says_what_it_kept_and_the_same_command_resumes(
    tmp_path, signum, code, said, ray
):
    """Ctrl-C or SIGTERM mid-run: one line, no partial shard, and a rerun completes the dataset."""
    args = [*SMALL, "splits.train=60", "shard_size=2", f"output={tmp_path}/ds"]
    args += [] if ray else ["--no-ray"]
    returncode, stderr, children = _stop_after_first_shard(signum, *args)
    assert returncode == code, stderr[-2000:]
    assert bool(children) is ray  # Ray's processes, all ended with the job
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(pid_alive(pid) for pid in children):
        time.sleep(0.5)
    assert not [pid for pid in children if pid_alive(pid)]
    last = stderr.strip().splitlines()[-1]
    assert last.startswith(f"make_dataset: {said}; ") and "rerun the same command" in last
    made = int(re.search(r"; (\d+) of the \d+ missing shards made and kept", last)[1])
    assert 1 <= made < 33 and "Traceback" not in stderr
    assert len(read_manifest(tmp_path / "ds" / "train")) == made
    assert not list((tmp_path / "ds").rglob(".*.tmp"))
    again = run_job(*SMALL, "splits.train=60", "shard_size=2", f"output={tmp_path}/ds", "--no-ray")
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"{33 - made} of 33 shards to make" in again.stderr
    assert f"so far: {made} of 33 shards made; " in again.stderr and "worker-hours" in again.stderr
    assert all(verify(tmp_path / "ds" / s).ok for s in ("train", "val", "test", "cf"))
