"""The Ray driver: real local Ray, 1 vs 2 workers byte-identical, a killed actor costs no data."""

from __future__ import annotations

import io
import os
import signal
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from pipeline.dataset.config import load_config  # noqa: E402
from pipeline.dataset.make import _maker_class, run_on_ray, start_ray  # noqa: E402
from pipeline.dataset.samples import instance_seeds, make_shard, read_timings  # noqa: E402
from pipeline.dataset.shards import iter_dataset, read_manifest, verify  # noqa: E402
from tests.pipeline.conftest import pid_alive  # noqa: E402

SMALL = [
    "problem=tsptw",
    "customers=8",
    "splits.train=8",
    "splits.val=2",
    "splits.test=2",
    "splits.cf=2",
    "shard_size=2",
    "route_solver.options.solution_limit=30",
]

pytestmark = pytest.mark.ray


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    start_ray(num_cpus=2)
    yield
    ray.shutdown()


def hashes(root):
    return {
        split: {k: v.sha256 for k, v in read_manifest(root / split).items()}
        for split in ("train", "val", "test", "cf")
    }


def test_one_or_two_workers_give_byte_identical_shards(tmp_path):
    """One or two Ray workers make byte-identical shards, and a rerun makes none."""
    one = load_config(None, [*SMALL, f"output={tmp_path}/one"])
    two = load_config(None, [*SMALL, f"output={tmp_path}/two"])
    first = run_on_ray(one, workers=1)
    second = run_on_ray(two, workers=2)
    assert first.shards == second.shards == 7 and first.instances == 14
    assert hashes(tmp_path / "one") == hashes(tmp_path / "two")
    assert all(verify(tmp_path / "two" / s).ok for s in ("train", "val", "test", "cf"))
    assert run_on_ray(two, workers=2).shards == 0  # a rerun finds nothing missing


def test_more_workers_than_cpus_finish_without_a_shard_stuck_on_a_waiting_actor(tmp_path):
    """3 workers on 2 CPUs: the third actor never starts, so it must never be given a shard."""
    config = load_config(None, [*SMALL, f"output={tmp_path}/many"])
    outcome = {}
    runner = threading.Thread(target=lambda: outcome.update(run=run_on_ray(config, workers=3)))
    runner.start()
    runner.join(timeout=300)
    assert not runner.is_alive(), "a shard waited on an actor that never got a CPU"
    assert outcome["run"].shards == 7


def test_a_local_ray_runs_its_shard_workers_at_normal_priority(tmp_path):
    """Ray nices its workers to 15; the job's own local Ray does not, and the run says nothing."""
    from pipeline.dataset.make import RayMakers

    config = load_config(None, [*SMALL, f"output={tmp_path}/nice"])
    makers = RayMakers(config, workers=1)
    try:
        while makers.waiting:
            makers.wait()
        assert list(makers.niceness.values()) == [os.nice(0)]
    finally:
        makers.close()


def test_niced_workers_are_named_with_the_setting_that_fixes_it():
    """Workers running niced are reported with the setting that stops it."""
    from pipeline.dataset.make import niceness_hint

    assert niceness_hint([0, 0]) is None and niceness_hint([]) is None
    assert "nice 15" in niceness_hint([0, 15]) and "RAY_worker_niceness=0" in niceness_hint([15])


def test_workers_niced_as_the_job_itself_is_are_not_warned_of():
    """A job started under ``nice 10`` hands 10 to its workers: only more than that is warned of."""
    from pipeline.dataset.make import niceness_hint

    assert niceness_hint([10, 10], own=10) is None
    assert "nice 15" in niceness_hint([10, 15], own=10) and "this job at 10" in niceness_hint(
        [15], 10
    )


def test_the_default_is_one_worker_per_cluster_cpu(tmp_path):
    """By default the job runs one shard worker per CPU of the cluster."""
    config = load_config(None, [*SMALL, f"output={tmp_path}/default"])
    log = io.StringIO()
    assert run_on_ray(config, progress=log).shards == 7
    assert "2 shard workers (1 CPU each)" in log.getvalue()
    assert "note: shard workers run at nice" not in log.getvalue()


def test_an_actor_killed_mid_shard_is_restarted_and_its_shard_retried():
    """A worker killed mid-shard is restarted and its shard made again, the same bytes."""
    config = load_config(
        None,
        [
            *SMALL,
            "customers=15",
            "splits.train=80",
            "shard_size=40",
            "route_solver.options.solution_limit=300",
        ],
    )
    maker = _maker_class().remote(config)
    first_pid, _ = ray.get(maker.identity.remote(), timeout=60)
    ref = maker.make.remote("train", 1)
    time.sleep(0.5)  # the shard is being made (it takes several seconds)
    ready, _ = ray.wait([ref], timeout=0)
    assert not ready  # still in flight when the actor dies
    ray.kill(maker, no_restart=False)
    result = ray.get(ref, timeout=300)
    expected = make_shard(config, "train", 1)
    assert [s.key for s in result.samples] == [s.key for s in expected.samples]
    assert [s.routes for s in result.samples] == [s.routes for s in expected.samples]
    assert (
        ray.get(maker.identity.remote(), timeout=60)[0] != first_pid
    )  # it really was a new process


def busy_shard_makers() -> list[int]:
    """PIDs of this test's ShardMaker actors making a shard right now (Ray sets their title);
    only this test's Ray, never another Ray running on the machine."""
    from pipeline.ray_watchdog import descendants

    found = []
    for pid in descendants(os.getpid()):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if cmdline.startswith("ray::ShardMaker.make"):
            found.append(pid)
    return found


def test_a_worker_killed_during_a_run_costs_no_data(tmp_path):
    """SIGKILL one actor's process mid-run: the dataset still verifies with exact counts."""
    config = load_config(
        None,
        [
            *SMALL,
            "customers=12",
            "splits.train=16",
            "splits.val=4",
            "splits.test=4",
            "splits.cf=2",
            "shard_size=4",
            "route_solver.options.solution_limit=200",
            f"output={tmp_path}/ds",
        ],
    )
    log, outcome = io.StringIO(), {}

    def run():
        outcome["summary"] = run_on_ray(config, workers=2, progress=log)

    driver = threading.Thread(target=run)
    driver.start()
    deadline, killed = time.monotonic() + 120, None
    while killed is None and time.monotonic() < deadline and driver.is_alive():
        busy = busy_shard_makers()
        if busy:
            killed = busy[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.05)
    driver.join(timeout=600)
    assert killed is not None, "no ShardMaker was seen making a shard"
    assert not pid_alive(killed)
    assert outcome["summary"].instances == 26
    root = tmp_path / "ds"
    for split, size in {"train": 16, "val": 4, "test": 4, "cf": 2}.items():
        assert verify(root / split).ok
        keys = [sample.key for sample in iter_dataset(root / split)]
        assert len(keys) == len(set(keys)) == size
        assert len(read_timings(root / split)) == size
    expected = {f"seed-{s:010d}" for i in range(4) for s in instance_seeds(config, "train", i)}
    assert {sample.key for sample in iter_dataset(root / "train")} == expected


def test_a_sigkilled_driver_leaves_no_ray_process_behind(tmp_path):
    """The embedded Ray's agents used to outlive a SIGKILLed driver; the watchdog ends them."""
    import subprocess
    import sys

    from pipeline.ray_watchdog import descendants

    args = [sys.executable, "jobs/make_dataset.py", *SMALL, "splits.train=4000", "shard_size=50",
            f"output={tmp_path}/ds"]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    for line in proc.stderr:  # wait until shards are being made (Ray is up)
        if line.startswith("[1/") or time.monotonic() > deadline:
            break
    started = descendants(proc.pid)
    assert started, "the job started no Ray processes"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(pid_alive(p) for p in started):
        time.sleep(0.5)
    left = [p for p in started if pid_alive(p)]
    assert not left, f"processes left behind: {left}"


def test_the_watchdog_never_targets_processes_that_are_not_rays():
    """The Ray watchdog leaves processes that are not Ray's alone."""
    import subprocess

    from pipeline.ray_watchdog import watch

    bystander = subprocess.Popen(["sleep", "30"])
    try:
        watchdog = watch()  # this test process runs the module's embedded Ray too
        assert watchdog is not None
        targets = {int(t.split(":")[0]) for t in watchdog.args[4:]}
        assert bystander.pid not in targets and targets
        watchdog.kill()
    finally:
        bystander.kill()
