"""Make a dataset's missing shards on Ray: actors make whole shards, the driver writes them.

Each actor holds its own solvers (LKH and OR-Tools stay in one process per
actor, where an LKH crash costs one retried task). The driver keeps at most
``2 x actors`` shards in flight, writes every finished shard and its manifest
entry itself (one writer per manifest), and shows progress. Actors restart
when they die and their shard task is retried, so a killed worker costs time,
never data: shards are pure functions of (config, split, index).

Under ``ray job submit`` the driver joins the cluster (``RAY_ADDRESS``);
run plainly it starts an embedded local Ray.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

from pipeline.config import DataConfig
from pipeline.generate import (
    ShardResult,
    ShardTools,
    make_shard,
    missing_shards,
    progress_line,
    save_shard,
)

ACTOR_OPTIONS = {"max_restarts": -1, "max_task_retries": 3}
# a shard whose task still fails after Ray's own retries is resubmitted this often
SHARD_ATTEMPTS = 3


class ShardFailed(RuntimeError):
    """A shard failed on every attempt; the reason of the last one is kept."""


@dataclass(frozen=True)
class RunSummary:
    """What a run made."""

    shards: int
    instances: int
    rejected: int
    seconds: float


def start_ray(num_cpus: int | None = None) -> None:
    """Join the cluster named by ``RAY_ADDRESS``, or start a local Ray on this machine."""
    import ray

    if ray.is_initialized():
        return
    if os.environ.get("RAY_ADDRESS"):
        ray.init(address=os.environ["RAY_ADDRESS"], log_to_driver=False)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)


def _maker_class():
    import ray

    @ray.remote(num_cpus=0.5, **ACTOR_OPTIONS)
    class ShardMaker:
        """A worker that makes whole shards for one config."""

        def __init__(self, config: DataConfig) -> None:
            self.config = config
            self.tools = ShardTools.for_config(config)

        def make(self, split: str, index: int) -> ShardResult:
            return make_shard(self.config, split, index, self.tools)

        def pid(self) -> int:
            return os.getpid()

    return ShardMaker


def run_on_ray(config: DataConfig, workers: int = 2, progress=sys.stderr) -> RunSummary:
    """Make every shard the manifests lack, on ``workers`` Ray actors."""
    import ray

    todo = missing_shards(config)
    started = time.perf_counter()
    maker = _maker_class()
    actors = [maker.remote(config) for _ in range(max(1, workers))]
    pending, queue, done, instances, rejected = {}, list(todo), 0, 0, 0
    attempts: dict[tuple[str, int], int] = {}
    limit = 2 * len(actors)
    next_actor = 0
    while queue or pending:
        while queue and len(pending) < limit:
            split, index = queue.pop(0)
            attempts[split, index] = attempts.get((split, index), 0) + 1
            ref = actors[next_actor % len(actors)].make.remote(split, index)
            next_actor += 1
            pending[ref] = (split, index)
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=600)
        if not ready:
            raise TimeoutError(f"no shard finished in 600 s (in flight: {list(pending.values())})")
        for ref in ready:
            split, index = pending.pop(ref)
            try:
                result: ShardResult = ray.get(ref)
            except (ray.exceptions.RayActorError, ray.exceptions.WorkerCrashedError) as exc:
                # the actor died more often than Ray retries a task: try the shard again
                if attempts[split, index] >= SHARD_ATTEMPTS:
                    raise ShardFailed(
                        f"{split} shard {index} failed {SHARD_ATTEMPTS} times; last: {exc}"
                    ) from exc
                print(f"{split} shard {index}: retrying after {type(exc).__name__}", file=progress)
                queue.append((split, index))
                continue
            save_shard(config, result)
            done += 1
            instances += len(result.samples)
            rejected += len(result.rejected)
            elapsed = time.perf_counter() - started
            print(
                progress_line(done, len(todo), result, instances, elapsed),
                file=progress,
                flush=True,
            )
    for actor in actors:
        ray.kill(actor)
    return RunSummary(done, instances, rejected, time.perf_counter() - started)
