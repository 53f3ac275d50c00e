"""Dataset shards: deterministic WebDataset tar files plus a verified manifest.

A dataset directory holds ``shard-000000.tar``, ... and ``manifest.json``.
Each sample of a shard is one instance with its route(s) and labels, stored
as the files ``<key>.instance.npz``, ``<key>.routes.json``,
``<key>.labels.json`` and ``<key>.meta.json`` (seed, solver, annotator,
objective, timings, the question for counterfactual samples).

Nothing is lost (docs/architecture.md): a shard is written to a temporary name and
renamed when complete; its manifest entry (sample count, bytes, sha256, seed
range, config hash) is written after the rename, atomically. The tar bytes
depend only on the samples (fixed mtime, owner and member order), so the same
config gives byte-identical shards however many workers made them.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tarfile
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pipeline.dataset.provenance import UNVERSIONED
from rex.errors import RexError
from rex.problems import instance_from_dict
from rex.problems.base import RoutingInstance

MANIFEST = "manifest.json"


class ShardError(RexError):
    """A shard or manifest is missing, truncated or altered; names the file."""


@dataclass(frozen=True)
class Sample:
    """One dataset sample: an instance, its routes, labels and a JSON record."""

    key: str
    instance: RoutingInstance
    routes: tuple[tuple[int, ...], ...]
    labels: tuple[tuple[int, ...], ...]
    meta: dict = field(default_factory=dict)

    @property
    def cvrp_kept(self) -> str:
        """The CVRP kept rule its labels were made by (recorded only when not rex's own)."""
        return self.meta.get("cvrp_kept", "unserved")

    @property
    def pctsptw_compared(self) -> str:
        """PCTSPTW's second compared problem its labels were made by (recorded when not rex's)."""
        return self.meta.get("pctsptw_compared", "tsptw")

    @property
    def label_rules(self) -> dict[str, str]:
        """Its label rules as :func:`rex.annotate.make_annotator` keywords."""
        return {"kept_rule": self.cvrp_kept, "pctsptw_compared": self.pctsptw_compared}


@dataclass(frozen=True)
class ShardEntry:
    """The manifest's record of one complete shard."""

    name: str
    samples: int
    bytes: int
    sha256: str
    first_seed: int
    last_seed: int
    config_hash: str
    audit: dict | None = None  # exact re-labelling of the shard's first routes (samples.py)
    # the sample-making code (pipeline/dataset/provenance.py); None: made before versions were recorded
    data_version: int | None = None
    commit: str | None = None
    # when the shard was written (Unix time) and the wall seconds it was being made; None:
    # made before these were recorded. A dataset card adds up its wall time from them.
    made_at: float | None = None
    seconds: float | None = None

    @property
    def making_span(self) -> tuple[float, float] | None:
        """``(start, end)`` wall-clock time of the shard's making; None where not recorded."""
        if self.made_at is None or self.seconds is None:
            return None
        return (self.made_at - self.seconds, self.made_at)

    @property
    def version(self) -> int:
        """The data version of the shard (entries without one are version 1)."""
        return UNVERSIONED if self.data_version is None else self.data_version


def shard_name(index: int) -> str:
    """File name of shard ``index``."""
    return f"shard-{index:06d}.tar"


def _npz_bytes(instance: RoutingInstance) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **{k: np.asarray(v) for k, v in instance.to_dict().items()})
    return buffer.getvalue()


def _json_bytes(value) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":")).encode()


def encode_sample(sample: Sample) -> list[tuple[str, bytes]]:
    """The tar members of one sample, in a fixed order."""
    return [
        (f"{sample.key}.instance.npz", _npz_bytes(sample.instance)),
        (f"{sample.key}.labels.json", _json_bytes([list(x) for x in sample.labels])),
        (f"{sample.key}.meta.json", _json_bytes(sample.meta)),
        (f"{sample.key}.routes.json", _json_bytes([list(r) for r in sample.routes])),
    ]


def decode_sample(key: str, files: dict[str, bytes]) -> Sample:
    """Rebuild a :class:`Sample` from its tar members (``{"instance.npz": ..., ...}``)."""
    try:
        with np.load(io.BytesIO(files["instance.npz"]), allow_pickle=False) as archive:
            data = {k: archive[k] for k in archive.files}
        data["problem"] = str(data["problem"])
        instance = instance_from_dict(data)
        routes = tuple(tuple(int(v) for v in r) for r in json.loads(files["routes.json"]))
        labels = tuple(tuple(int(v) for v in r) for r in json.loads(files["labels.json"]))
        meta = json.loads(files["meta.json"])
    except (KeyError, ValueError, OSError) as exc:
        raise ShardError(f"sample {key!r} is incomplete or corrupted: {exc}") from None
    return Sample(key, instance, routes, labels, meta)


def write_shard(
    directory: str | os.PathLike,
    index: int,
    samples: list[Sample],
    config_hash: str,
    audit: dict | None = None,
    *,
    data_version: int | None = None,
    commit: str | None = None,
    seconds: float | None = None,
) -> ShardEntry:
    """Write shard ``index`` atomically and record it in the manifest.

    ``data_version`` and ``commit`` (:mod:`pipeline.dataset.provenance`) go into its entry,
    with the time it was written and ``seconds``, the wall time it took to make.

    Returns
    -------
    ShardEntry
        What the manifest now says of the shard.
    """
    directory = Path(directory)
    if not samples:
        raise ShardError(f"shard {index} would be empty")
    name = shard_name(index)
    tmp = directory / f".{name}.tmp"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        provenance = {"data_version": data_version, "commit": commit, "seconds": seconds}
        return _write_shard(directory, name, tmp, samples, config_hash, audit, provenance)
    except OSError as exc:
        tmp.unlink(missing_ok=True)  # never leave a partial shard behind
        raise ShardError(
            f"cannot write {name} into {directory}: {exc.strerror or exc} "
            "(the shards written before are intact; rerun to resume)"
        ) from None
    except BaseException:
        # Ctrl-C or a stop signal mid-write: the same, and the interruption goes on up
        tmp.unlink(missing_ok=True)
        raise


def _write_shard(directory, name, tmp, samples, config_hash, audit, provenance) -> ShardEntry:
    digest = hashlib.sha256()
    with open(tmp, "wb") as raw:
        with tarfile.open(fileobj=raw, mode="w", format=tarfile.USTAR_FORMAT) as tar:
            for sample in samples:
                for member, payload in encode_sample(sample):
                    info = tarfile.TarInfo(member)
                    info.size, info.mtime, info.mode = len(payload), 0, 0o644
                    info.uid = info.gid = 0
                    info.uname = info.gname = ""
                    tar.addfile(info, io.BytesIO(payload))
        raw.flush()
        os.fsync(raw.fileno())
    data = tmp.read_bytes()
    digest.update(data)
    os.replace(tmp, directory / name)
    made_at = time.time()
    seeds = [int(s.meta.get("seed", -1)) for s in samples]
    entry = ShardEntry(
        name,
        len(samples),
        len(data),
        digest.hexdigest(),
        min(seeds),
        max(seeds),
        config_hash,
        audit,
        **provenance,
        made_at=made_at,
    )
    _update_manifest(directory, entry)
    return entry


def split_dirs(directory: str | os.PathLike) -> list[Path]:
    """``[directory]`` when it is one split (it has a manifest), else those of its splits
    (train, val, test, cf, in that order) that have one; empty when neither."""
    from pipeline.dataset.config import SPLIT_NAMES

    root = Path(directory)
    if (root / MANIFEST).exists():
        return [root]
    return [root / s for s in SPLIT_NAMES if (root / s / MANIFEST).exists()]


def require_splits(directory: str | os.PathLike, splits: tuple[str, ...]) -> None:
    """Refuse a dataset that lacks one of ``splits`` (or holds more than one config), in the
    job's first second: the jobs that read it import torch and Lightning after this.

    Raises
    ------
    ShardError
        Naming the first split directory with no shards.
    """
    root = Path(directory)
    check_dataset(root)
    for split in splits:
        require_manifest(root / split)


def require_manifest(directory: str | os.PathLike) -> dict[str, ShardEntry]:
    """The manifest's entries, refusing a split that has none.

    Raises
    ------
    ShardError
        When ``directory`` has no manifest or an empty one.
    """
    manifest = read_manifest(directory)
    if not manifest:
        raise ShardError(f"{directory}: no shards (no or empty manifest.json)")
    return manifest


def read_manifest(directory: str | os.PathLike) -> dict[str, ShardEntry]:
    """The manifest's entries by shard name (empty when there is no manifest yet)."""
    path = Path(directory) / MANIFEST
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        return {e["name"]: ShardEntry(**e) for e in data["shards"]}
    except (ValueError, KeyError, TypeError) as exc:
        raise ShardError(f"manifest {str(path)!r} is corrupted: {exc}") from None


def _update_manifest(directory: Path, entry: ShardEntry) -> None:
    entries = read_manifest(directory)
    entries[entry.name] = entry
    payload = {"shards": [asdict(entries[k]) for k in sorted(entries)]}
    tmp = directory / f".{MANIFEST}.tmp"
    tmp.write_text(json.dumps(payload, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, directory / MANIFEST)


@dataclass(frozen=True)
class VerifyReport:
    """Outcome of :func:`verify`: shards that check out, and problems by file name."""

    good: tuple[str, ...]
    problems: tuple[str, ...]
    data_versions: tuple[int, ...] = ()  # of the manifest's entries

    @property
    def ok(self) -> bool:
        """True when every manifest entry matches its shard."""
        return not self.problems


def verify(
    directory: str | os.PathLike,
    *,
    decode: bool = True,
    on_shard: Callable[[int, int], None] | None = None,
) -> VerifyReport:
    """Recompute every shard's size, sha256 and sample count against the manifest.

    Parameters
    ----------
    directory : path
        A split directory (one ``manifest.json``).
    decode : bool
        Also decode every sample and count them: most of the time a verification takes
        (minutes for a paper-size N = 50 dataset, where sizes and sha256 take seconds).
        Without it a shard whose bytes match the manifest is taken as written.
    on_shard : callable, optional
        Called as ``on_shard(checked, total)`` after each manifest entry (for progress).
    """
    directory = Path(directory)
    if not (directory / MANIFEST).exists():
        return VerifyReport((), (f"{directory}: no {MANIFEST}",))
    good, problems = [], []
    manifest = read_manifest(directory)
    hashes = sorted({e.config_hash for e in manifest.values()})
    if len(hashes) > 1:
        problems.append(f"{directory}: shards of {len(hashes)} configs mixed ({', '.join(hashes)})")
    versions = tuple(sorted({e.version for e in manifest.values()}))
    if len(versions) > 1:
        problems.append(
            f"{directory}: shards of data versions {', '.join(map(str, versions))} mixed "
            "(made by different sample-making code)"
        )
    for done, (name, entry) in enumerate(manifest.items(), 1):
        problem = _entry_problem(directory / name, entry, decode)
        if problem is None:
            good.append(name)
        else:
            problems.append(f"{name}: {problem}")
        if on_shard is not None:
            on_shard(done, len(manifest))
    return VerifyReport(tuple(good), tuple(problems), versions)


def _entry_problem(path: Path, entry: ShardEntry, decode: bool) -> str | None:
    """What is wrong with the shard at ``path`` against its manifest entry, or None."""
    if not path.exists():
        return "missing"
    data = path.read_bytes()
    if len(data) != entry.bytes:
        return f"{len(data)} bytes, manifest says {entry.bytes} (truncated or altered)"
    if hashlib.sha256(data).hexdigest() != entry.sha256:
        return "sha256 differs from the manifest (altered)"
    if not decode:
        return None
    try:
        count = sum(1 for _ in iter_shard(path))
    except ShardError as exc:
        return str(exc)
    if count != entry.samples:
        return f"{count} samples, manifest says {entry.samples}"
    return None


def iter_shard(path, name: str | None = None) -> Iterator[Sample]:
    """The samples of one shard (a path, or a binary file object named by ``name``), in order."""
    is_file = hasattr(path, "read")
    label = name or str(path)
    try:
        with (
            tarfile.open(fileobj=path, mode="r") if is_file else tarfile.open(path, mode="r")
        ) as tar:
            current, files = None, {}
            for member in tar:
                key, _, extension = member.name.partition(".")
                if current is not None and key != current:
                    yield decode_sample(current, files)
                    files = {}
                current = key
                files[extension] = tar.extractfile(member).read()
            if current is not None:
                yield decode_sample(current, files)
    except (tarfile.TarError, OSError) as exc:
        raise ShardError(f"shard {label!r} cannot be read: {exc}") from None


def iter_dataset(directory: str | os.PathLike, *, checked: bool = False) -> Iterable[Sample]:
    """Every sample of a dataset, shard by shard in manifest order.

    With ``checked``, each shard's size and sha256 are compared with the
    manifest before it is read, and a mismatch raises ``ShardError`` naming it.
    """
    manifest = read_manifest(directory)
    for name in sorted(manifest):
        if checked:
            yield from iter_checked_shard(Path(directory) / name, manifest[name])
        else:
            yield from iter_shard(Path(directory) / name)


def iter_checked_shard(path: str | os.PathLike, entry: ShardEntry) -> Iterator[Sample]:
    """The samples of one shard after checking its bytes against its manifest entry."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ShardError(f"shard {str(path)!r} cannot be read: {exc}") from None
    if len(data) != entry.bytes:
        raise ShardError(
            f"shard {str(path)!r} has {len(data)} bytes, its manifest says {entry.bytes} "
            "(truncated or altered): run `rex data verify` and regenerate it"
        )
    if hashlib.sha256(data).hexdigest() != entry.sha256:
        raise ShardError(
            f"shard {str(path)!r} does not match its manifest sha256 (altered): "
            "run `rex data verify` and regenerate it"
        )
    samples = list(iter_shard(io.BytesIO(data), name=str(path)))
    if len(samples) != entry.samples:
        raise ShardError(
            f"shard {str(path)!r} holds {len(samples)} samples, manifest {entry.samples}"
        )
    yield from samples


def check_dataset(directory: str | os.PathLike) -> None:
    """Refuse a dataset (a root of split directories, or one split) made by more than one
    config or data version: every reader checks this, so a split copied in from another
    dataset is never read as this one's.

    Raises
    ------
    ShardError
        Naming the splits and the config hashes (or data versions) that differ.
    """
    root = Path(directory)
    hashes: dict[str, set[str]] = {}
    versions: dict[int, set[str]] = {}
    for split in split_dirs(root):
        for entry in read_manifest(split).values():
            hashes.setdefault(entry.config_hash, set()).add(split.name)
            versions.setdefault(entry.version, set()).add(split.name)
    if len(hashes) > 1:
        parts = "; ".join(f"{', '.join(sorted(v))}: {k}" for k, v in sorted(hashes.items()))
        raise ShardError(
            f"{root} mixes shards of {len(hashes)} configs ({parts}): one dataset, one config"
        )
    if len(versions) > 1:
        parts = "; ".join(f"{', '.join(sorted(v))}: {k}" for k, v in sorted(versions.items()))
        raise ShardError(
            f"{root} mixes shards of data versions ({parts}): made by different sample-making code"
        )


def dataset_version(data_dir: str | os.PathLike) -> int | None:
    """The data version of a dataset's training split (None when it mixes versions or has
    no manifest)."""
    entries = read_manifest(Path(data_dir) / "train").values()
    versions = {e.version for e in entries}
    return versions.pop() if len(versions) == 1 else None
