"""A remade dataset checked against a published manifest summary, split by split."""

from __future__ import annotations

import json
import shutil

import pytest

from pipeline.dataset.card import SUMMARY
from pipeline.dataset.config import load_config, save_config
from pipeline.dataset.summary_check import compare_summary, read_summary
from rex.cli import main
from rex.errors import RexError
from tests.pipeline.conftest import TINY


@pytest.fixture(scope="module")
def remade(tiny_dataset, tmp_path_factory):
    """A copy of the tiny dataset with the config its job would have saved beside it."""
    root = tmp_path_factory.mktemp("remade") / "tsptw8"
    shutil.copytree(tiny_dataset, root)
    save_config(load_config(None, [*TINY, f"output={root}"]))
    return root


def _verify_against(dataset, summary) -> int:
    return main(["data", "verify", "--quick", str(dataset), "--against", str(summary)])


def _published(tiny_dataset, tmp_path, change=None):
    """A copy of the dataset's own summary, changed by ``change(payload)`` when given."""
    payload = json.loads((tiny_dataset / SUMMARY).read_text())
    if change is not None:
        change(payload)
    path = tmp_path / SUMMARY
    path.write_text(json.dumps(payload))
    return path


def test_a_dataset_matches_its_own_summary_on_every_split(remade, tiny_dataset, tmp_path, capsys):
    """Every split of the dataset against the summary its card published: the same."""
    assert _verify_against(remade, _published(tiny_dataset, tmp_path)) == 0
    against = json.loads(capsys.readouterr().out)["against"]
    assert against["splits"] == {"train": "same", "val": "same", "test": "same", "cf": "same"}
    assert against["incomplete"] == {}


def test_a_split_of_other_bytes_or_labels_fails_naming_the_split_and_fields(
    remade, tiny_dataset, tmp_path, capsys
):
    """Other bytes and other seeds in the published train split: exit 2, one message naming
    train's two fields with both values; the other splits are not named."""

    def change(payload):
        payload["train"]["bytes"] += 512
        payload["train"]["seeds"][1] += 1

    made = json.loads((tiny_dataset / SUMMARY).read_text())["train"]
    assert _verify_against(remade, _published(tiny_dataset, tmp_path, change)) == 2
    error = capsys.readouterr().err
    assert f"train: bytes: made {made['bytes']}, published {made['bytes'] + 512}" in error
    assert f"seeds: made {made['seeds']}, published " in error
    assert "val:" not in error and "test:" not in error


def test_labels_that_differ_outside_the_audit_fail_and_an_older_summary_skips_them(
    remade, tiny_dataset, tmp_path
):
    """One train edge moved to another class: the split differs on its labels alone; the same
    summary without label counts (as written before they were counted) matches."""
    made = json.loads((tiny_dataset / SUMMARY).read_text())["train"]["labels"]
    assert sum(made) > 0

    def moved(payload):
        payload["train"]["labels"][0] -= 1
        payload["train"]["labels"][1] += 1

    matches = {
        m.split: m for m in compare_summary(remade, _published(tiny_dataset, tmp_path, moved))
    }
    assert matches["train"].state == "differs"
    assert matches["train"].differing == (
        f"labels: made {made}, published {[made[0] - 1, made[1] + 1, *made[2:]]}",
    )
    assert {m.state for s, m in matches.items() if s != "train"} == {"same"}

    def older(payload):
        for split in payload.values():
            del split["labels"]

    assert {
        m.state for m in compare_summary(remade, _published(tiny_dataset, tmp_path, older))
    } == {"same"}


def test_a_split_made_in_part_is_counted_not_failed(remade, tiny_dataset, tmp_path):
    """A published split of more shards than made here is incomplete, not a difference."""

    def change(payload):
        payload["test"]["shards"] += 3

    matches = compare_summary(remade, _published(tiny_dataset, tmp_path, change))
    states = {m.split: (m.state, m.made, m.published) for m in matches}
    made = states["train"][1]
    assert states["train"] == ("same", made, made)
    assert states["test"][0] == "incomplete" and states["test"][2] == states["test"][1] + 3


@pytest.mark.parametrize(
    ("text", "says"),
    [("[1, 2]", "expected a JSON object of splits"), ("{not json", "not JSON"), ("{}", "object")],
)
def test_a_file_that_is_not_a_summary_is_refused(tmp_path, text, says):
    """A list, broken JSON or an empty object is refused, naming the file."""
    path = tmp_path / "published.json"
    path.write_text(text)
    with pytest.raises(RexError, match=says):
        read_summary(path)
