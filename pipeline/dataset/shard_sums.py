"""A dataset's shard hashes as a ``SHA256SUMS`` file, and a remade dataset checked against it.

Shards are never committed, but a dataset is a pure function of its config, split and
shard index, so anyone can make it again. The card records every shard's sha256 in the
format of coreutils' ``sha256sum`` (``<hash>  <split>/<shard>``, paths relative to the
dataset root), so a remade dataset can be checked shard by shard against the published
one: with ``rex data verify DIR --against SHA256SUMS``, or, from the dataset's root, with
``sha256sum -c`` itself. A shard that differs names the seeds whose samples changed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from pipeline.dataset.config import SPLIT_NAMES
from pipeline.dataset.shards import read_manifest, split_dirs
from rex.errors import RexError

SUMS = "SHA256SUMS"
_LINE = re.compile(r"^([0-9a-f]{64}) [ *](\S+)$")


def shard_entries(root: str | Path) -> dict:
    """``{"<split>/<shard>": ShardEntry}`` of every shard the manifests of dataset ``root`` list.

    ``root`` may also be one split directory; its shards are then still named
    ``<split>/<shard>``, so that they match the dataset's published file.
    """
    return {
        f"{split.name}/{entry.name}": entry
        for split in split_dirs(root)
        for entry in sorted(read_manifest(split).values(), key=lambda e: e.name)
    }


def shard_sums(root: str | Path) -> dict[str, str]:
    """``{"<split>/<shard>": sha256}`` of dataset (or split) ``root``, from its manifests."""
    return {name: entry.sha256 for name, entry in shard_entries(root).items()}


def format_sums(sums: dict[str, str]) -> str:
    """The ``sha256sum`` text of ``sums``, one shard a line, in split and shard order."""
    order = {split: i for i, split in enumerate(SPLIT_NAMES)}
    names = sorted(sums, key=lambda name: (order.get(name.split("/", 1)[0], len(order)), name))
    return "".join(f"{sums[name]}  {name}\n" for name in names)


def read_sums(path: str | Path) -> dict[str, str]:
    """The shard hashes of a ``SHA256SUMS`` file; a line that is not ``<hash>  <path>`` is
    refused with its number."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise RexError(f"cannot read shard hashes from {path}: {exc}") from exc
    sums = {}
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        match = _LINE.match(line)
        if match is None:
            raise RexError(
                f"{path} line {number}: {line[:80]!r}; expected '<64 hex digits>  <split>/<shard>'"
                " (sha256sum's format)"
            )
        sums[match.group(2)] = match.group(1)
    if not sums:
        raise RexError(f"{path} lists no shard hashes")
    return sums


@dataclass(frozen=True)
class SumsComparison:
    """A dataset's shard hashes against a published list.

    Attributes
    ----------
    matched : int
        Shards present in both with the same hash.
    differing : tuple of str
        Shards present in both whose hashes differ.
    not_published : tuple of str
        Shards of the dataset the list does not name (another config or size).
    not_made : int
        Shards the list names that the dataset does not have (yet): a partial remake
        (the first test shards, say) is checked on the shards it has.
    """

    matched: int
    differing: tuple[str, ...]
    not_published: tuple[str, ...]
    not_made: int

    @property
    def ok(self) -> bool:
        """Every shard the dataset has is published, with the same bytes."""
        return not self.differing and not self.not_published


def compare_sums(made: dict[str, str], published: dict[str, str]) -> SumsComparison:
    """Compare the shard hashes of a dataset (``made``) with a published list."""
    both = made.keys() & published.keys()
    return SumsComparison(
        matched=sum(made[name] == published[name] for name in both),
        differing=tuple(sorted(name for name in both if made[name] != published[name])),
        not_published=tuple(sorted(made.keys() - published.keys())),
        not_made=len(published.keys() - made.keys()),
    )
