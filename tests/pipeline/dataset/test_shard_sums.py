"""A dataset's SHA256SUMS, and a remade copy checked against it."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess

import pytest

from pipeline.dataset.shard_sums import SUMS, compare_sums, read_sums
from rex.cli import main
from rex.errors import RexError


def _file_hashes(root):
    return {
        str(path.relative_to(root)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in root.glob("*/shard-*.tar")
    }


def test_the_card_lists_every_shard_with_the_sha256_of_its_bytes(tiny_dataset):
    """SHA256SUMS holds one line per shard file, each the hash of the file's bytes."""
    assert read_sums(tiny_dataset / SUMS) == _file_hashes(tiny_dataset)
    lines = (tiny_dataset / SUMS).read_text().splitlines()
    assert [line.split("  ", 1)[1].split("/")[0] for line in lines] == sorted(
        (line.split("  ", 1)[1].split("/")[0] for line in lines),
        key=["train", "val", "test", "cf"].index,
    )  # split order, as the card's tables


@pytest.mark.skipif(shutil.which("sha256sum") is None, reason="no coreutils sha256sum")
def test_sha256sum_checks_the_dataset_from_its_root(tiny_dataset):
    """The file is in coreutils' format: ``sha256sum -c`` from the root passes."""
    done = subprocess.run(
        ["sha256sum", "-c", SUMS], cwd=tiny_dataset, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.count(": OK") == len(_file_hashes(tiny_dataset))


def test_compare_counts_matches_differences_and_shards_on_either_side_only():
    """Both-sided shards match or differ; one-sided ones are not made or not published."""
    made = {"train/a": "1", "train/b": "2", "test/c": "3"}
    published = {"train/a": "1", "train/b": "9", "cf/d": "4"}
    comparison = compare_sums(made, published)
    assert (comparison.matched, comparison.differing) == (1, ("train/b",))
    assert (comparison.not_published, comparison.not_made) == (("test/c",), 1)
    assert not comparison.ok
    assert compare_sums({"train/a": "1"}, published).ok  # a partial remake that agrees


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("not a hash line\n", "line 1: 'not a hash line'"),
        (f"{'a' * 64}  train/x.tar\n{'g' * 64}  train/y.tar\n", "line 2:"),
        ("\n\n", "lists no shard hashes"),
    ],
)
def test_a_malformed_list_is_refused_naming_its_line(tmp_path, text, says):
    """A line that is not '<hash>  <path>', or an empty file, is refused in one message."""
    (tmp_path / SUMS).write_text(text)
    with pytest.raises(RexError, match=says):
        read_sums(tmp_path / SUMS)


def test_verify_against_the_published_list_passes_and_counts(tiny_dataset, capsys):
    """The dataset against its own list: every shard matches, none is missing."""
    assert main(["data", "verify", "--quick", str(tiny_dataset), "--against",
                 str(tiny_dataset / SUMS)]) == 0  # fmt: skip
    against = json.loads(capsys.readouterr().out)["against"]
    assert against["matched"] == len(_file_hashes(tiny_dataset))
    assert against["not_made"] == 0


def test_one_split_is_checked_on_its_own_shards(tiny_dataset, capsys):
    """A split directory matches its shards and counts the other splits' as not made."""
    assert main(["data", "verify", "--quick", str(tiny_dataset / "test"), "--against",
                 str(tiny_dataset / SUMS)]) == 0  # fmt: skip
    against = json.loads(capsys.readouterr().out)["against"]
    tests = sum(name.startswith("test/") for name in _file_hashes(tiny_dataset))
    assert against["matched"] == tests
    assert against["not_made"] == len(_file_hashes(tiny_dataset)) - tests


def test_a_shard_that_differs_is_named_with_its_seeds(tiny_dataset, tmp_path, capsys):
    """One changed hash in the list fails the check, naming that shard and its seeds."""
    lines = (tiny_dataset / SUMS).read_text().splitlines()
    digest, name = lines[1].split("  ")
    lines[1] = f"{'0' * 64}  {name}"
    (tmp_path / SUMS).write_text("\n".join(lines) + "\n")
    assert main(["data", "verify", "--quick", str(tiny_dataset), "--against",
                 str(tmp_path / SUMS)]) == 2  # fmt: skip
    error = capsys.readouterr().err
    assert f"1 shard(s) differ from {tmp_path / SUMS}: {name} (seeds " in error
    assert f"({len(lines) - 1} shard(s) match)" in error
    assert digest != "0" * 64


def test_a_shard_the_list_does_not_name_fails(tiny_dataset, tmp_path, capsys):
    """A dataset with shards the published list lacks is another dataset."""
    lines = (tiny_dataset / SUMS).read_text().splitlines()
    (tmp_path / SUMS).write_text("\n".join(lines[1:]) + "\n")
    assert main(["data", "verify", "--quick", str(tiny_dataset), "--against",
                 str(tmp_path / SUMS)]) == 2  # fmt: skip
    assert f"1 shard(s) that {tmp_path / SUMS} does not list: " in capsys.readouterr().err
