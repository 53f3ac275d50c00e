"""Which code made a dataset: the data version of its samples and the commit of the code.

A dataset made over several runs must be made by one version of the
sample-making code, or its shards mix two definitions of a sample. Every
change to what a shard holds (its bytes, for the same config) bumps
:data:`DATA_VERSION`; ``tests/pipeline/dataset/test_provenance.py`` holds the shard
digests of a small fixed config per version, and fails when the bytes change
while the version does not. Each manifest entry records the version and the
commit that made it, and a resume into a dataset of another version is
refused (:func:`pipeline.dataset.samples.missing_shards`).

Versions
--------
1
    Shards made before data versions were recorded: their manifest entries
    carry none (read as version 1).
2
    A counterfactual whose question cannot be built draws another question on
    the same test instance (the draw count is in the sample's ``redraws``);
    only when no question can be built is the instance replaced.
"""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

#: the version of the sample-making code (see the module docstring for what each changed)
DATA_VERSION = 2

#: what a manifest entry without a recorded version was made by
UNVERSIONED = 1

_REPOSITORY = Path(__file__).resolve().parents[2]


#: tracked folders a job writes its records into: changed, they leave the code as committed
RECORD_FOLDERS = ("results", "models")


@functools.cache
def code_commit() -> str:
    """The commit of the code that runs, ``+dirty`` when tracked files differ from it.

    ``REX_COMMIT`` names it where the code runs outside its git checkout (a Ray
    job's uploaded working directory, an image); ``unknown`` when neither tells.
    """
    given = os.environ.get("REX_COMMIT")
    if given:
        return given
    return checkout_commit(_REPOSITORY)


def checkout_commit(repository: str | os.PathLike) -> str:
    """HEAD of the git checkout at ``repository``, ``+dirty`` when a tracked file outside
    :data:`RECORD_FOLDERS` differs from it (a card or model an experiment published there is
    a record, not code); ``unknown`` outside a checkout."""
    records = [f":(exclude){folder}" for folder in RECORD_FOLDERS]
    try:
        head = _git(repository, "rev-parse", "HEAD")
        dirty = _git(
            repository, "status", "--porcelain", "--untracked-files=no", "--", ".", *records
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{head}+dirty" if dirty else head


def _git(repository: str | os.PathLike, *args: str) -> str:
    done = subprocess.run(
        ["git", "-C", str(repository), *args],
        capture_output=True,
        text=True,
        timeout=10,
        check=True,
    )
    return done.stdout.strip()
