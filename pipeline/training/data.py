"""Dataset shards as classifier inputs: a sharded iterable dataset and its LightningDataModule.

Shards are split between ranks and DataLoader workers (each shard is read by
exactly one worker per epoch); training shuffles the shard order and a
buffer of samples with a seed that depends on the epoch, so runs repeat.
Every shard is checked against its manifest before it is read: a corrupted
shard stops training with a ``ShardError`` naming the file.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, IterableDataset, get_worker_info

from pipeline.dataset.shards import iter_checked_shard, require_manifest
from rex.model.augment import augment_dihedral
from rex.model.inputs import RouteExample, collate, examples_from_routes


@dataclass(frozen=True)
class ShardSlice:
    """The first ``take`` samples of one shard (all of them when the whole shard is used)."""

    path: Path
    entry: object
    take: int


def shard_slices(directory: str | Path, limit: int | None = None) -> list[ShardSlice]:
    """The shards of a split in manifest order, cut after ``limit`` samples."""
    directory = Path(directory)
    manifest = require_manifest(directory)
    slices, remaining = [], limit
    for name in sorted(manifest):
        entry = manifest[name]
        take = entry.samples if remaining is None else min(entry.samples, remaining)
        if take <= 0:
            break
        slices.append(ShardSlice(directory / name, entry, take))
        if remaining is not None:
            remaining -= take
    return slices


def first_sample(directory: str | Path):
    """The first sample of a dataset split (checked against its manifest)."""
    first = shard_slices(directory, limit=1)[0]
    return next(iter_checked_shard(first.path, first.entry))


def sample_problem(sample) -> tuple[str, int]:
    """(problem, customers) of a sample's instance."""
    return sample.instance.problem, sample.instance.num_nodes - 1


def dataset_problem(directory: str | Path) -> tuple[str, int]:
    """(problem, customers) of a dataset split, read from its first sample."""
    return sample_problem(first_sample(directory))


class RouteShards(IterableDataset):
    """Classifier examples from the shards of one split.

    Parameters
    ----------
    directory
        Split directory (with ``manifest.json``).
    shuffle
        Shuffle shard order and samples (within a buffer) every epoch.
    seed
        Base seed of the shuffles.
    limit
        Use only the first ``limit`` samples (in manifest order).
    buffer
        Samples held for shuffling.
    join_vehicles
        One sequence per instance for CVRP (see ``ClassifierConfig.join_vehicles``).
    cache
        A dict that keeps every shard's examples after its first read (keyed by
        shard path), so later epochs neither re-read nor rebuild them; shared
        across the per-epoch datasets of one run, in one process (no workers).
    """

    def __init__(
        self,
        directory: str | Path,
        *,
        shuffle: bool = False,
        seed: int = 0,
        limit: int | None = None,
        buffer: int = 2048,
        cache: dict | None = None,
        join_vehicles: bool = True,
    ) -> None:
        self.slices = shard_slices(directory, limit)
        self.join_vehicles = join_vehicles
        self.shuffle, self.seed, self.buffer = shuffle, seed, buffer
        self.cache = cache
        self.epoch = 0
        #: examples the next iteration drops first: the part of the epoch a resumed run
        #: trained before it was stopped (:class:`ResumableLoader`)
        self.skip = 0

    def __len__(self) -> int:
        return sum(s.take for s in self.slices)

    def set_epoch(self, epoch: int) -> None:
        """Choose the shuffle of ``epoch`` (called by the data module)."""
        self.epoch = epoch

    def my_slices(self) -> list[ShardSlice]:
        """The shards this (rank, worker) reads: every ``k``-th of the epoch's order."""
        order = list(range(len(self.slices)))
        if self.shuffle:
            np.random.default_rng([self.seed, self.epoch]).shuffle(order)
        info = get_worker_info()
        worker, workers = (info.id, info.num_workers) if info else (0, 1)
        rank, ranks = 0, 1
        if torch.distributed.is_available() and torch.distributed.is_initialized():
            rank, ranks = torch.distributed.get_rank(), torch.distributed.get_world_size()
        part, parts = rank * workers + worker, ranks * workers
        return [self.slices[i] for i in order[part::parts]]

    def __iter__(self) -> Iterator[RouteExample]:
        skip, self.skip = self.skip, 0
        # the same order as the stopped run's, so its rest follows
        yield from itertools.islice(self._ordered(), skip, None)

    def _ordered(self) -> Iterator[RouteExample]:
        info = get_worker_info()
        worker = info.id if info else 0
        rng = np.random.default_rng([self.seed, self.epoch, worker, 1])
        held: list[RouteExample] = []
        for piece in self.my_slices():
            for example in self._examples(piece):
                if not self.shuffle:
                    yield example
                    continue
                held.append(example)
                if len(held) >= self.buffer:
                    yield held.pop(int(rng.integers(len(held))))
        rng.shuffle(held)
        yield from held

    def _examples(self, piece: ShardSlice) -> Iterator[RouteExample]:
        """The examples of one shard slice, from the cache when it holds them."""
        key = (str(piece.path), piece.take)
        if self.cache is not None and key in self.cache:
            yield from self.cache[key]
            return
        made = []
        for i, sample in enumerate(iter_checked_shard(piece.path, piece.entry)):
            if i >= piece.take:
                break
            example = examples_from_routes(
                sample.instance, sample.routes, sample.labels, join_vehicles=self.join_vehicles
            )
            made.append(example)
            yield example
        if self.cache is not None and len(made) == piece.take:
            self.cache[key] = made


class ResumableLoader(DataLoader):
    """The training loader, whose place in an epoch travels in a mid-epoch checkpoint.

    Lightning saves a loader's ``state_dict`` in the checkpoint and hands it back to
    ``load_state_dict`` when a run resumes. The state is the epoch and the batches trained
    in it (``trained``: the trainer's processed-batch count, since Lightning fetches a
    batch ahead of the one it trains); a resume into that epoch drops those batches' routes
    from the epoch's order, so the run goes on with the batches it had not trained. Only
    without loader workers, whose batches interleave.
    """

    trained = None  # () -> batches trained in the current epoch; set by the data module

    def state_dict(self) -> dict:
        batches = self.trained() if self.trained is not None and not self.num_workers else 0
        return {"epoch": self.dataset.epoch, "batches": int(batches)}

    def load_state_dict(self, state: dict) -> None:
        batches = int(state.get("batches", 0))
        if self.num_workers or state.get("epoch") != self.dataset.epoch:
            return  # another epoch's place (a checkpoint from an epoch end), or workers
        if 0 < batches < len(self):
            self.dataset.skip = batches * self.batch_size


class RouteDataModule(L.LightningDataModule):
    """Train / val / test (and CF test) loaders over a dataset directory."""

    def __init__(
        self,
        data_dir: str,
        batch_size: int = 256,
        num_workers: int = 0,
        seed: int = 1234,
        train_limit: int | None = None,
        val_limit: int | None = None,
        test_limit: int | None = None,
        cache: bool = True,
        join_vehicles: bool = True,
        augment: str = "none",
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.root = Path(data_dir)
        # examples are built once per run; worker processes could not hand their cache back
        self._cache: dict | None = {} if cache and num_workers == 0 else None

    def _loader(
        self, split: str, *, shuffle: bool, limit: int | None, kind: type = DataLoader
    ) -> DataLoader:
        dataset = RouteShards(
            self.root / split,
            shuffle=shuffle,
            seed=self.hparams.seed,
            limit=limit,
            cache=self._cache,
            join_vehicles=self.hparams.join_vehicles,
        )
        if shuffle and self.trainer is not None:
            dataset.set_epoch(self.trainer.current_epoch)
        workers = min(self.hparams.num_workers, len(dataset.slices))
        return kind(
            dataset,
            batch_size=self.hparams.batch_size,
            collate_fn=collate,
            num_workers=workers,
        )

    def transfer_batch_to_device(self, batch, device, dataloader_idx):
        return batch.to(device)

    def on_after_batch_transfer(self, batch, dataloader_idx):
        if (
            self.hparams.augment == "dihedral"
            and self.trainer is not None
            and self.trainer.training
        ):
            # one generator per optimizer step: a resumed run draws the same symmetries
            step = self.trainer.global_step
            generator = torch.Generator().manual_seed(self.hparams.seed * 1_000_003 + step)
            batch = augment_dihedral(batch, generator)
        return batch

    def train_size(self) -> int:
        """Training instances used (``train_limit`` applied)."""
        slices = shard_slices(self.root / "train", self.hparams.train_limit)
        return sum(s.take for s in slices)

    def train_dataloader(self) -> DataLoader:
        loader = self._loader(
            "train", shuffle=True, limit=self.hparams.train_limit, kind=ResumableLoader
        )
        trainer = self.trainer
        if trainer is not None:
            progress = trainer.fit_loop.epoch_loop.batch_progress
            loader.trained = lambda: progress.current.processed
        return loader

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False, limit=self.hparams.val_limit)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False, limit=self.hparams.test_limit)
