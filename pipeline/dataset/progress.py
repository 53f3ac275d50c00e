"""How far a dataset job has got: shards and instances per split, and the work left.

A paper-size dataset takes many hours and is made across several runs of the
same command; this says, from the manifests (and the per-sample timing sidecars
of shards made before manifests recorded making times) alone, what is made and
how many worker-hours the rest needs at the rate measured so far (each split at
its own rate: counterfactual samples cost other work than actual ones).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pipeline.dataset.config import DataConfig
from pipeline.dataset.samples import read_timings, shard_count, split_sizes
from pipeline.dataset.shards import read_manifest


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


#: shards the recent pace is measured over: enough to span both workers' shards, few enough
#: to follow a change of what runs beside the job
RECENT_SHARDS = 20


def recent_pace(entries) -> float | None:
    """Instances per wall-clock second over the last :data:`RECENT_SHARDS` shards made.

    From their manifest entries: their samples over the time from the first one's start
    to the last one's end, so shards made side by side count once each. None with fewer
    than two timed shards.
    """
    spans = sorted(
        ((e.making_span, e.samples) for e in entries if e.making_span is not None),
        key=lambda item: item[0][1],
    )[-RECENT_SHARDS:]
    if len(spans) < 2:
        return None
    start = min(span[0] for span, _ in spans)
    seconds = spans[-1][0][1] - start
    return sum(samples for _, samples in spans) / seconds if seconds > 0 else None


@dataclass(frozen=True)
class DatasetProgress:
    """Every split of one dataset config (:func:`dataset_progress`).

    ``pace``: instances per wall-clock second over the last shards made, in any split
    (:func:`recent_pace`); None before two shards are timed.
    """

    splits: tuple[SplitProgress, ...]
    pace: float | None = None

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

    @property
    def wall_hours_left(self) -> float | None:
        """Wall-clock hours the missing instances take at the recent :attr:`pace` (what the
        job's workers made together lately; splits that audit more cost more than that)."""
        if not self.pace:
            return None
        return sum(s.instances_left for s in self.splits) / self.pace / 3600

    def line(self) -> str:
        """One line for the job's start: what is made and the work left."""
        made = f"{self.shards_made} of {self.shards} shards made"
        hours, rate = self.worker_hours_left, self.seconds_per_instance
        if hours is None:
            return f"{made}; no rate measured yet"
        left = sum(s.instances_left for s in self.splits)
        return (
            f"{made}; {left:,} instances left, about {hours:.1f} worker-hours at the "
            f"{rate:.3f} s per instance measured so far"
        )

    def as_dict(self) -> dict:
        """JSON-ready summary (``rex data progress``)."""
        hours = self.worker_hours_left
        return {
            "shards_made": self.shards_made,
            "shards": self.shards,
            "seconds_per_instance": _rounded(self.seconds_per_instance, 4),
            "worker_hours_left": _rounded(hours, 2),
            "recent_instances_per_second": _rounded(self.pace, 3),
            "wall_hours_left_at_recent_pace": _rounded(self.wall_hours_left, 2),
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
    splits, entries = [], []
    for split, instances in split_sizes(config).items():
        total = shard_count(config, split)
        if not total:
            continue
        directory = Path(config.output) / split
        made = read_manifest(directory)
        entries.extend(made.values())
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
    return DatasetProgress(tuple(splits), recent_pace(entries))


def _seconds_per_instance(directory: Path, made: dict) -> float | None:
    """Worker seconds per instance of a split's made shards (see :class:`SplitProgress`)."""
    timed = [e for e in made.values() if e.seconds is not None and e.samples]
    if timed:
        return sum(e.seconds for e in timed) / sum(e.samples for e in timed)
    seconds = [t.solve_seconds + t.annotate_seconds for t in read_timings(directory, made)]
    return sum(seconds) / len(seconds) if seconds else None
