"""Make a dataset's missing shards: one loop, shards made in this process or by Ray actors.

:func:`make_dataset` is the whole job: it builds the config's solvers and
annotators here first (a bad option fails before any worker starts), locks
the output directory, and hands the missing shards to *makers*, one shard per
idle maker, writing every finished shard and its manifest entry itself (one
writer per manifest). The in-process maker and the Ray makers behave the
same; only where the work runs differs.

Ray actors each hold their own solvers (LKH and OR-Tools stay in one process
per actor, where an LKH crash costs one retried task). There is no liveness
timeout: a shard may take hours on a slow node. Ray restarts a dead actor and
retries its task; a shard that still fails is resubmitted up to
``SHARD_ATTEMPTS`` times. While shards are in flight the driver prints their
progress (instances done, rate, ETA) every ``PROGRESS_SECONDS``.

Under ``ray job submit`` the driver joins the cluster (``RAY_ADDRESS``);
run plainly it starts an embedded local Ray.
"""

from __future__ import annotations

import fcntl
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from pipeline.dataset.audit_gate import AuditGate, AuditHopeless
from pipeline.dataset.config import ConfigError, DataConfig, save_config
from pipeline.dataset.samples import (
    ShardResult,
    ShardTools,
    make_shard,
    missing_shards,
    save_shard,
    split_sizes,
)
from rex.wall_time import wall_time

ACTOR_OPTIONS = {"max_restarts": -1, "max_task_retries": 3}
# a shard whose task still fails after Ray's own retries is resubmitted this often
SHARD_ATTEMPTS = 3
PROGRESS_SECONDS = 30.0


class ShardFailed(RuntimeError):
    """A shard failed on every attempt; the reason of the last one is kept."""


@dataclass(frozen=True)
class RunSummary:
    """What a run made."""

    shards: int
    instances: int
    rejected: int
    seconds: float


@dataclass
class InFlight:
    """A shard being made: where it is and how far it got."""

    split: str
    index: int
    started: float
    done: int = 0


def start_ray(num_cpus: int | None = None) -> None:
    """Join the cluster named by ``RAY_ADDRESS``, or start a local Ray on this machine."""
    import ray

    if ray.is_initialized():
        return
    with _sigterm_kept():
        if os.environ.get("RAY_ADDRESS"):
            ray.init(address=os.environ["RAY_ADDRESS"], log_to_driver=False)
        else:  # "local": a new embedded Ray, never a cluster that happens to run on this machine
            # its workers are this job's own: Ray's default nice 15 would let any other busy
            # process on the machine starve them (CVRP-20 shards fell from 17 to 0.3 instances/s)
            os.environ.setdefault("RAY_worker_niceness", "0")
            ray.init(
                address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False
            )
            from pipeline.ray_watchdog import watch

            watch()  # a SIGKILLed driver would leave Ray's agents running


@contextmanager
def _sigterm_kept():
    """Give back the driver's own Python SIGTERM handler after ``ray.init``.

    Ray's core installs a C-level handler that aborts the driver (exit -6) on
    SIGTERM, skipping every ``finally``; a job that handles SIGTERM itself
    (``jobs/make_dataset.py``: stop, say what was kept) gets its handler back.
    """
    own = signal.getsignal(signal.SIGTERM)
    mine = callable(own) and threading.current_thread() is threading.main_thread()
    try:
        yield
    finally:
        if mine:
            signal.signal(signal.SIGTERM, own)


class OutputBusy(ConfigError):
    """Another job holds the dataset's output lock; ``pid`` is its process where recorded."""

    def __init__(self, message: str, pid: int | None) -> None:
        super().__init__(message)
        self.pid = pid


@contextmanager
def output_lock(
    output: str | os.PathLike, *, wait: float | None = None, progress=None, between=None
):
    """Hold ``<output>/.lock`` while a job writes the dataset.

    A second job is refused (:class:`OutputBusy`), or with ``wait`` (seconds between tries)
    waits for the first to let go, saying so once on ``progress``: two experiments that
    declare the same dataset make it once, the second using what the first made.
    ``between()``, when given, is called after every try (the caller's other work).
    """
    root = Path(output)
    path = root / ".lock"
    try:
        root.mkdir(parents=True, exist_ok=True)
        handle = open(path, "a+")  # held for the whole job
    except OSError as exc:
        raise ConfigError(
            f"output={str(root)!r} cannot be written: {exc.strerror or exc}"
        ) from None
    try:
        said = False
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip()
                pid = int(holder) if holder.isdigit() else None
                job = f"another job (pid {pid})" if pid else "another job"
                if wait is None:
                    raise OutputBusy(
                        f"{job} is writing the dataset {str(root)!r} (lock {str(path)!r}); wait "
                        "for it to finish or choose another output",
                        pid,
                    ) from None
                if not said and progress is not None:
                    print(
                        f"{root}: being made by {job}; waiting for it to finish",
                        file=progress,
                        flush=True,
                    )
                said = True
                time.sleep(wait)
                if between is not None:
                    between()
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        yield
    finally:
        handle.close()


def lock_holder(output: str | os.PathLike) -> int | None:
    """The pid of the job holding ``<output>/.lock`` now, else None (also where unknown).

    Read from the kernel's lock table (``/proc/locks``), never by taking the lock: a probe
    that held it for an instant could refuse the very job it asks about. The pid written
    in the file alone does not say it: it stays there after the job lets go.
    """
    try:
        info = (Path(output) / ".lock").stat()
        table = Path("/proc/locks").read_text()
    except OSError:
        return None
    device = f"{os.major(info.st_dev):02x}:{os.minor(info.st_dev):02x}:{info.st_ino}"
    for line in table.splitlines():
        fields = line.split()
        # "1: FLOCK  ADVISORY  WRITE 4711 fe:00:5589079 0 EOF" (blocked waiters have "->")
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == device:
            return int(fields[4]) if fields[4].isdigit() else None
    return None


def lock_held_since(output: str | os.PathLike) -> float | None:
    """When the job holding ``<output>/.lock`` now took it (Unix time), else None.

    The holder writes its pid into the file as it takes the lock, so the file's time is the
    job's start: a pace read from shards written since then leaves out the hours before a
    restart, when nothing ran.
    """
    if lock_holder(output) is None:
        return None
    try:
        return (Path(output) / ".lock").stat().st_mtime
    except OSError:
        return None


# --------------------------------------------------------------------------- makers


def niceness_hint(niceness: Sequence[int], own: int = 0) -> str | None:
    """A warning when shard workers run niced more than this job (``own``), else None.

    Ray nices its workers to 15 by default; a job started under ``nice`` passes its own
    niceness to the local Ray's workers, which is what its user asked for, not a warning.
    """
    worst = max(niceness, default=own)
    if worst <= own:
        return None
    return (
        f"note: shard workers run at nice {worst} (Ray's default for its workers), this job "
        f"at {own}: beside other busy processes on the same node they get little CPU; start "
        "the cluster with RAY_worker_niceness=0 (e.g. RAY_worker_niceness=0 ray start --head "
        "...) if the node is shared"
    )


class LocalMakers:
    """Makes one shard at a time in this process (``--no-ray``)."""

    def __init__(self, config: DataConfig, tools: ShardTools, progress) -> None:
        self.config, self.tools, self.progress = config, tools, progress
        self.queue: list[InFlight] = []

    @property
    def idle(self) -> int:
        return 0 if self.queue else 1

    @property
    def busy(self) -> bool:
        return bool(self.queue)

    waiting = 0  # this process is the one worker, always running

    @property
    def niceness(self) -> dict[int, int]:
        """None to report: this process runs at the nice it was started with."""
        return {}

    def submit(self, split: str, index: int) -> None:
        self.queue.append(InFlight(split, index, time.perf_counter()))

    def wait(self):
        """Make the queued shard; yields ``(flight, result, error)``."""
        flight = self.queue.pop(0)
        last = [time.perf_counter()]

        def on_sample(done: int) -> None:
            flight.done = done
            if time.perf_counter() - last[0] >= PROGRESS_SECONDS:
                last[0] = time.perf_counter()
                print(in_flight_line([flight], self.config), file=self.progress, flush=True)

        result = make_shard(self.config, flight.split, flight.index, self.tools, on_sample)
        return [(flight, result, None)]

    def in_flight(self) -> list[InFlight]:
        return list(self.queue)

    def close(self) -> None:
        pass


def _maker_class(num_cpus: float = 1.0):
    import ray

    # two threads: `progress` answers while `make` runs
    @ray.remote(num_cpus=num_cpus, max_concurrency=2, **ACTOR_OPTIONS)
    class ShardMaker:
        """A worker that makes whole shards for one config."""

        def __init__(self, config: DataConfig) -> None:
            self.config = config
            self.tools = ShardTools.for_config(config)
            self.done = 0

        def make(self, split: str, index: int) -> ShardResult:
            self.done = 0

            def on_sample(done: int) -> None:
                self.done = done

            return make_shard(self.config, split, index, self.tools, on_sample)

        def progress(self) -> int:
            return self.done

        def identity(self) -> tuple[int, int]:
            """(process id, niceness): answered once the actor runs."""
            return os.getpid(), os.nice(0)

    return ShardMaker


class RayMakers:
    """Ray actors, one shard each at a time: work goes to whichever actor is idle."""

    def __init__(self, config: DataConfig, workers: int, num_cpus: float = 1.0) -> None:
        maker = _maker_class(num_cpus)
        self.actors = [maker.remote(config) for _ in range(workers)]
        # an actor gets work only once it runs: one that waits for a CPU (more workers than
        # the cluster has, or a node still being added) must not sit on a shard meanwhile
        self.starting = {actor.identity.remote(): i for i, actor in enumerate(self.actors)}
        self.niceness: dict[int, int] = {}  # actor -> its process's niceness, once it runs
        self.free: list[int] = []
        self.pending: dict = {}  # ref -> (actor index, InFlight)

    @property
    def idle(self) -> int:
        return len(self.free)

    @property
    def busy(self) -> bool:
        return bool(self.pending)

    @property
    def waiting(self) -> int:
        """Actors not running yet (waiting for a CPU)."""
        return len(self.starting)

    def submit(self, split: str, index: int) -> None:
        actor = self.free.pop(0)
        ref = self.actors[actor].make.remote(split, index)
        self.pending[ref] = (actor, InFlight(split, index, time.perf_counter()))

    def wait(self):
        """Finished shards within ``PROGRESS_SECONDS``; yields ``(flight, result, error)``."""
        import ray

        ready, _ = ray.wait(
            [*self.pending, *self.starting], num_returns=1, timeout=PROGRESS_SECONDS
        )
        finished = []
        for ref in ready:
            if ref in self.starting:
                actor = self.starting.pop(ref)
                try:
                    _, self.niceness[actor] = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    raise ShardFailed(f"shard worker {actor} could not start: {exc}") from exc
                self.free.append(actor)
                continue
            actor, flight = self.pending.pop(ref)
            self.free.append(actor)
            try:
                finished.append((flight, ray.get(ref), None))
            except (ray.exceptions.RayActorError, ray.exceptions.WorkerCrashedError) as exc:
                finished.append((flight, None, exc))
        return finished

    def in_flight(self) -> list[InFlight]:
        """The shards in flight with their progress (an actor that does not answer keeps its last)."""
        import ray

        flights = []
        for actor, flight in self.pending.values():
            try:
                flight.done = ray.get(self.actors[actor].progress.remote(), timeout=10)
            except (ray.exceptions.GetTimeoutError, ray.exceptions.RayError):
                pass
            flights.append(flight)
        return flights

    def close(self) -> None:
        import ray

        for actor in self.actors:
            ray.kill(actor)


# --------------------------------------------------------------------------- the loop


def in_flight_line(flights: list[InFlight], config: DataConfig) -> str:
    """Progress of the shards in flight: instances done, rate and ETA per shard."""
    now, parts = time.perf_counter(), []
    for f in flights:
        elapsed = now - f.started
        rate = f.done / elapsed if elapsed > 0 else 0.0
        total = _shard_total(config, f.split, f.index)
        eta = wall_time((total - f.done) / rate) if rate > 0 else "?"
        parts.append(f"{f.split} shard {f.index}: {f.done}/{total} ({rate:.2f} inst/s, ETA {eta})")
    return "  in flight: " + "; ".join(parts)


def _shard_total(config: DataConfig, split: str, index: int) -> int:
    return min(config.shard_size, split_sizes(config)[split] - index * config.shard_size)


def progress_line(
    done: int, total: int, result: ShardResult, instances: int, elapsed: float
) -> str:
    """One line per finished shard: shards done, this shard's counts, rate and ETA."""
    eta = elapsed / done * (total - done)
    return (
        f"[{done}/{total}] {result.split} shard {result.index}: {len(result.samples)} samples, "
        f"{len(result.rejected)} rejected | {instances / elapsed:.2f} inst/s, ETA {wall_time(eta)}"
    )


def cluster_workers() -> int:
    """One worker per CPU of the (started) Ray cluster, at least one."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def make_dataset(
    config: DataConfig,
    *,
    workers: int | None = None,
    use_ray: bool = True,
    progress=sys.stderr,
    wait: float | None = None,
    between=None,
) -> RunSummary:
    """Make every shard the manifests of ``config.output`` lack.

    Parameters
    ----------
    config : DataConfig
        The dataset.
    workers : int, optional
        Ray actors (one CPU each; default: one per CPU of the cluster). More than
        the cluster has is allowed (an autoscaler may add nodes): an actor gets
        work once it runs. Ignored without Ray.
    use_ray : bool
        Make shards on Ray actors (joining ``RAY_ADDRESS`` or a local Ray), or here.
    wait : float, optional
        When another job is writing the output: seconds between tries to take it over once
        that job lets go (then only what it left is made). Default: refuse at once.
    between : callable, optional
        Called with no argument after each finished shard and, on Ray, at least every
        ``PROGRESS_SECONDS`` while shards are made (and after each try while waiting for
        the output): the experiment submits its other steps there as they become ready.

    Raises
    ------
    ConfigError
        Bad worker count, another job holding the output (:class:`OutputBusy`, unless
        ``wait``), or an output that holds shards of another config.
    UnsupportedError
        A solver or annotator option the config names does not exist (raised
        here, before any worker starts).
    ShardFailed
        A shard failed on every attempt.
    AuditHopeless
        The labels audited so far cannot reach ``audit.min_agreement``
        (:mod:`pipeline.dataset.audit_gate`); the shards made are kept.
    """
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers={workers!r}: expected a positive integer")
    tools = ShardTools.for_config(config)  # fails here, on the driver, for a bad option
    with output_lock(config.output, wait=wait, progress=progress, between=between):
        todo = missing_shards(config)  # refuses another config's output: keep its config.yaml
        save_config(config)
        started = time.perf_counter()
        if use_ray and todo:
            start_ray()
            workers = workers or cluster_workers()
            print(f"{workers} shard workers (1 CPU each)", file=progress, flush=True)
            makers = RayMakers(config, workers)
        else:
            makers = LocalMakers(config, tools, progress)
        try:
            return _run(config, todo, makers, progress, started, between)
        finally:
            makers.close()


def _run(config, todo, makers, progress, started, between=None) -> RunSummary:
    gate = AuditGate.for_config(config)  # a resumed job that cannot pass stops at once
    if todo and (reason := gate.verdict()):
        raise AuditHopeless(reason)
    queue = list(todo)
    attempts: dict[tuple[str, int], int] = {}
    done = instances = rejected = 0
    last_report = time.perf_counter()
    hinted = False
    while queue or makers.busy:
        while queue and makers.idle:
            split, index = queue.pop(0)
            attempts[split, index] = attempts.get((split, index), 0) + 1
            makers.submit(split, index)
        finished = makers.wait()
        if between is not None:
            between()
        if not hinted and (hint := niceness_hint(makers.niceness.values(), os.nice(0))):
            print(hint, file=progress, flush=True)
            hinted = True
        for flight, result, error in finished:
            key = (flight.split, flight.index)
            if error is not None:
                if attempts[key] >= SHARD_ATTEMPTS:
                    raise ShardFailed(
                        f"{flight.split} shard {flight.index} failed {SHARD_ATTEMPTS} times; "
                        f"last: {error}"
                    ) from error
                print(
                    f"{flight.split} shard {flight.index}: retrying after {type(error).__name__}",
                    file=progress,
                    flush=True,
                )
                queue.append(key)
                continue
            save_shard(config, result, seconds=time.perf_counter() - flight.started)
            gate.add(result.audit)
            if reason := gate.verdict():
                raise AuditHopeless(reason)
            done += 1
            instances += len(result.samples)
            rejected += len(result.rejected)
            elapsed = time.perf_counter() - started
            print(
                progress_line(done, len(todo), result, instances, elapsed),
                file=progress,
                flush=True,
            )
            last_report = time.perf_counter()
        if not finished or time.perf_counter() - last_report >= PROGRESS_SECONDS:
            flights = makers.in_flight()
            waiting = makers.waiting
            if flights or waiting:
                line = in_flight_line(flights, config) if flights else "  in flight: none"
                if waiting:
                    line += f"; {waiting} worker(s) waiting for a CPU"
                print(line, file=progress, flush=True)
                last_report = time.perf_counter()
    return RunSummary(done, instances, rejected, time.perf_counter() - started)


def run_on_ray(config: DataConfig, workers: int | None = None, progress=sys.stderr) -> RunSummary:
    """Make every missing shard on ``workers`` Ray actors (:func:`make_dataset` with Ray)."""
    return make_dataset(config, workers=workers, use_ray=True, progress=progress)
