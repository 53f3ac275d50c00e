"""How far a dataset job has got: shards and instances per split, and the work left.

A paper-size dataset takes many hours and is made across several runs of the
same command; this says, from the manifests (and the per-sample timing sidecars
of shards made before manifests recorded making times) alone, what is made and
how many worker-hours the rest needs at the rate measured so far (each split at
its own rate: counterfactual samples cost other work than actual ones).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from pipeline.dataset.config import DataConfig
from pipeline.dataset.samples import read_timings, shard_count, split_sizes
from pipeline.dataset.shards import read_manifest
from rex.wall_time import wall_time


@dataclass(frozen=True)
class SplitProgress:
    """One split: shards and instances made against the config's, and their measured cost.

    ``seconds_per_instance`` is the made shards' worker seconds per instance: the
    seconds their manifest entries say each took to make (routes, labels, the audit's
    extra labels, writing) over their instances; for shards whose entries record no
    time, the mean of their samples' solve + annotate seconds (None before any shard
    of the split is made).
    """

    split: str
    shards_made: int
    shards: int
    instances_made: int
    instances: int
    seconds_per_instance: float | None

    @property
    def instances_left(self) -> int:
        """Instances still to make (rejected seeds are replaced, so the config's count)."""
        return self.instances - self.instances_made


#: a running dataset's pace is read from the shards it wrote in this window, and only from
#: those its current driver wrote: a window reaching back past a restart would count the
#: hours nothing ran (an ETA of days for a job hours from done)
RATE_WINDOW_SECONDS = 1800.0


def dataset_eta(
    output: str | Path, left: int, now: float | None = None, since: float | None = None
) -> dict | None:
    """A running dataset's pace from the shards written in the last
    :data:`RATE_WINDOW_SECONDS` (their files' times) and after ``since`` (the driver's start,
    when known): ``shards_per_hour`` and ``eta_seconds`` for the ``left`` shards; None with
    fewer than three such shards."""
    now = time.time() if now is None else now
    start = now - RATE_WINDOW_SECONDS
    if isinstance(since, (int, float)):
        start = max(start, since)
    times = sorted(
        t for path in Path(output).glob("*/shard-*.tar") if (t := path.stat().st_mtime) >= start
    )
    if len(times) < 3 or times[-1] <= times[0]:
        return None
    per_second = (len(times) - 1) / (times[-1] - times[0])
    return {"shards_per_hour": round(3600 * per_second, 1), "eta_seconds": round(left / per_second)}


@dataclass(frozen=True)
class DatasetProgress:
    """Every split of one dataset config (:func:`dataset_progress`).

    ``eta``: the pace of the shards written lately and the wall time left at it
    (:func:`dataset_eta`: ``shards_per_hour``, ``eta_seconds``); None when too few shards
    came lately (no job running, or one just started).
    """

    splits: tuple[SplitProgress, ...]
    eta: dict | None = None

    @property
    def shards_made(self) -> int:
        return sum(s.shards_made for s in self.splits)

    @property
    def shards(self) -> int:
        return sum(s.shards for s in self.splits)

    @property
    def seconds_per_instance(self) -> float | None:
        """The mean over every made sample (None before the first shard)."""
        made = [s for s in self.splits if s.seconds_per_instance is not None]
        count = sum(s.instances_made for s in made)
        if not count:
            return None
        return sum(s.seconds_per_instance * s.instances_made for s in made) / count

    @property
    def worker_hours_left(self) -> float | None:
        """Worker-hours the missing instances need: each split at its own measured rate, a
        split not started yet at the mean rate. None before anything is measured.

        The rate is the shards' making time in their workers, under whatever else ran
        then (the exact audit is some 15 % of a TSPTW-50 training shard).
        """
        mean = self.seconds_per_instance
        if mean is None:
            return None
        seconds = sum(
            s.instances_left * (s.seconds_per_instance if s.seconds_per_instance else mean)
            for s in self.splits
        )
        return seconds / 3600

    def line(self) -> str:
        """One line: what is made and the work left, and the wall time left at the recent
        pace while shards keep coming (the job's start line, ``rex data progress --line``)."""
        made = f"{self.shards_made} of {self.shards} shards made"
        hours, rate = self.worker_hours_left, self.seconds_per_instance
        if hours is None:
            return f"{made}; no rate measured yet"
        left = sum(s.instances_left for s in self.splits)
        line = (
            f"{made}; {left:,} instances left, about {hours:.1f} worker-hours at the "
            f"{rate:.3f} s per instance measured so far"
        )
        if self.eta is not None:
            line += (
                f"; {self.eta['shards_per_hour']:g} shards/h lately: ETA "
                f"{wall_time(self.eta['eta_seconds'])}"
            )
        return line

    def as_dict(self) -> dict:
        """JSON-ready summary (``rex data progress``)."""
        hours = self.worker_hours_left
        return {
            "shards_made": self.shards_made,
            "shards": self.shards,
            "seconds_per_instance": _rounded(self.seconds_per_instance, 4),
            "worker_hours_left": _rounded(hours, 2),
            "shards_per_hour": self.eta["shards_per_hour"] if self.eta else None,
            "eta_seconds": self.eta["eta_seconds"] if self.eta else None,
            "splits": {
                s.split: {
                    "shards_made": s.shards_made,
                    "shards": s.shards,
                    "instances_made": s.instances_made,
                    "instances": s.instances,
                    "seconds_per_instance": _rounded(s.seconds_per_instance, 4),
                }
                for s in self.splits
            },
        }


def _rounded(value: float | None, digits: int) -> float | None:
    return None if value is None else round(value, digits)


def dataset_progress(config: DataConfig) -> DatasetProgress:
    """What ``config``'s output holds so far, split by split.

    Only shards the manifest lists count, and only their timing sidecars: a
    sidecar whose shard was interrupted before it was listed is left out.
    """
    splits = []
    for split, instances in split_sizes(config).items():
        total = shard_count(config, split)
        if not total:
            continue
        directory = Path(config.output) / split
        made = read_manifest(directory)
        splits.append(
            SplitProgress(
                split,
                len(made),
                total,
                sum(entry.samples for entry in made.values()),
                instances,
                _seconds_per_instance(directory, made),
            )
        )
    left = sum(s.shards - s.shards_made for s in splits)
    from pipeline.dataset.make import lock_held_since

    # only the running job's shards: a pace reaching back past a restart counts hours of nothing
    eta = dataset_eta(config.output, left, since=lock_held_since(config.output))
    return DatasetProgress(tuple(splits), eta)


def _seconds_per_instance(directory: Path, made: dict) -> float | None:
    """Worker seconds per instance of a split's made shards (see :class:`SplitProgress`)."""
    timed = [e for e in made.values() if e.seconds is not None and e.samples]
    if timed:
        return sum(e.seconds for e in timed) / sum(e.samples for e in timed)
    seconds = [t.solve_seconds + t.annotate_seconds for t in read_timings(directory, made)]
    return sum(seconds) / len(seconds) if seconds else None
