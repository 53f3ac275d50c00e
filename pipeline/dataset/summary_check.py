"""A remade dataset checked against a published ``manifest_summary.json``, split by split.

Cards written before ``SHA256SUMS`` existed publish no shard hashes, but each publishes its
manifest summary: per split, the shards, samples and bytes, the seeds, the config hash and
data version, the rejections and the exact audit's confusion matrix, and in summaries written
since it was added the edge labels per class. A remade split with the same figures holds the
same instances (the seeds) in shards of the same sizes, with audited labels that meet the exact
ones the same way; only the label counts see labels that differ outside the audit, and only a
shard's hash sees every byte. This is what ``rex data verify DIR --against
manifest_summary.json`` compares; ``SHA256SUMS``, where a card has it, compares every shard's
bytes.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from rex.errors import RexError

#: the summary's fields that say which data a split holds (not when or by which commit)
FINGERPRINT = (
    "shards",
    "samples",
    "bytes",
    "config_hashes",
    "seeds",
    "rejected",
    "audited_routes",
    "audit_confusion",
    "data_versions",
    "labels",  # counted from every sample, so only where the published summary has them
)


@dataclass(frozen=True)
class SplitMatch:
    """One split of a remade dataset against its published summary.

    Attributes
    ----------
    split : str
        The split's name.
    state : {"same", "differs", "incomplete"}
        Every fingerprint field equal; some differ; or fewer shards made than published (not
        compared yet).
    differing : tuple of str
        The fields that differ, each as ``field: made X, published Y``.
    made, published : int
        Shards of the split made here and in the published dataset.
    """

    split: str
    state: str
    differing: tuple[str, ...]
    made: int
    published: int


def read_summary(path: str | Path) -> dict[str, dict]:
    """A published ``manifest_summary.json``: its splits' summaries.

    Raises
    ------
    RexError
        When the file cannot be read, is not JSON, or holds no split summary.
    """
    try:
        payload = json.loads(Path(path).read_text())
    except OSError as exc:
        raise RexError(f"cannot read the published summary {str(path)!r}: {exc.strerror}") from None
    except ValueError as exc:
        raise RexError(f"{path} is not a manifest summary (not JSON: {exc})") from None
    if (
        not isinstance(payload, dict)
        or not payload
        or not all(isinstance(v, dict) and "shards" in v for v in payload.values())
    ):
        raise RexError(
            f"{path} is not a manifest summary: expected a JSON object of splits, each with "
            "its shards, samples, bytes, seeds and audit"
        )
    return payload


def compare_summary(root: str | Path, published: str | Path) -> list[SplitMatch]:
    """Each split of the dataset at ``root`` against the published summary, in its order.

    A split made only in part is ``incomplete`` (its figures are not final yet), not a
    failure, so a remake can be checked as its splits complete.
    """
    from pipeline.dataset.card import class_counts, split_summary
    from pipeline.dataset.config import saved_config
    from rex.problems.compared import CLASS_NAMES

    config = saved_config(root)
    classes = len(CLASS_NAMES[config.problem])
    matches = []
    for split, theirs in read_summary(published).items():
        summary = split_summary(config, split)
        made, wanted = summary.shards, theirs["shards"]
        if made < wanted:
            matches.append(SplitMatch(split, "incomplete", (), made, wanted))
            continue
        fields = [f for f in FINGERPRINT if f in theirs and (f != "labels" or theirs[f])]
        if "labels" in fields:  # the one field that reads every sample
            counts = class_counts(Path(root) / split, classes)[0]
            summary = replace(summary, labels=tuple(int(n) for n in counts))
        ours = json.loads(json.dumps(asdict(summary)))  # lists, as theirs
        differing = tuple(
            f"{field}: made {ours.get(field)}, published {theirs.get(field)}"
            for field in fields
            if ours.get(field) != theirs[field]
        )
        matches.append(
            SplitMatch(split, "differs" if differing else "same", differing, made, wanted)
        )
    return matches
