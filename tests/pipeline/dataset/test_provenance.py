"""Data versions: shard bytes are pinned per version, recorded, printed and enforced on resume."""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import pytest

from pipeline.dataset.card import write_card
from pipeline.dataset.cli import _verify
from pipeline.dataset.config import ConfigError, load_config
from pipeline.dataset.provenance import DATA_VERSION, code_commit
from pipeline.dataset.samples import (
    ShardTools,
    instance_seeds,
    make_shard,
    missing_shards,
    save_shard,
)
from pipeline.dataset.shards import MANIFEST, iter_dataset, read_manifest
from rex.errors import RexError

# a small fixed config: TSPTW routes by OR-Tools, LKH labels with an exact audit, a CF split
FINGERPRINT = [
    "problem=tsptw",
    "customers=8",
    "splits.train=6",
    "splits.val=3",
    "splits.test=6",
    "splits.cf=6",
    "shard_size=3",
    "route_solver.options.solution_limit=30",
    "annotator=lkh",
    "audit.min_routes=2",
]

#: sha256 over the shard files of the FINGERPRINT and REDRAW datasets, per data version. A
#: change to what a shard holds must bump pipeline.dataset.provenance.DATA_VERSION and add its digest.
SHARD_DIGESTS = {
    2: "320730ec99cf2b6af08192b635f49e0af471d2c93d5e6492269f887d8fff3a55",
}

# PCTSPTW-12 test routes of which one's first question has no counterfactual PyVRP can build
REDRAW = [
    "problem=pctsptw",
    "customers=12",
    "splits.train=0",
    "splits.val=0",
    "splits.test=10",
    "splits.cf=10",
    "shard_size=10",
    "seed=2",
    "route_solver.name=pyvrp",
    "route_solver.options={iterations: 30}",
    "annotator=lkh",
    "audit.fraction=0",
]


def make_all(overrides: list[str], output: Path):
    """Make every shard of the config in this process; the config."""
    config = load_config(None, [*overrides, f"output={output}"])
    tools = ShardTools.for_config(config)
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index, tools))
    return config


def shard_digest(root: Path) -> str:
    """sha256 over every shard file of a dataset, in split and shard order."""
    digest = hashlib.sha256()
    for path in sorted(root.glob("**/shard-*.tar")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def test_shard_bytes_change_only_with_the_data_version(tmp_path):
    """The fixed configs' shards hash to the digest recorded for the current data version."""
    make_all(FINGERPRINT, tmp_path / "fingerprint")
    make_all(REDRAW, tmp_path / "redraw")
    assert DATA_VERSION in SHARD_DIGESTS, f"no digest recorded for data version {DATA_VERSION}"
    assert shard_digest(tmp_path) == SHARD_DIGESTS[DATA_VERSION], (
        "the shards' bytes changed: bump pipeline.dataset.provenance.DATA_VERSION and record the new "
        "digest in SHARD_DIGESTS"
    )


def test_manifest_entries_record_data_version_and_commit(tmp_path):
    """Every manifest entry names the data version and the commit that made it."""
    config = make_all([*FINGERPRINT[:6], "shard_size=6", "splits.cf=0"], tmp_path / "d")
    entries = read_manifest(Path(config.output) / "train")
    assert entries
    for entry in entries.values():
        assert entry.data_version == DATA_VERSION
        assert entry.commit == code_commit()
    if (Path(__file__).resolve().parents[3] / ".git").exists():  # a git checkout names its commit
        assert code_commit() != "unknown"


def test_a_resume_into_another_data_version_is_refused_naming_both(tmp_path):
    """Missing shards plus shards of an older data version: the resume is refused."""
    config = make_all([*FINGERPRINT[:6], "shard_size=3", "splits.cf=0"], tmp_path / "d")
    manifest = Path(config.output) / "train" / MANIFEST
    data = json.loads(manifest.read_text())
    for entry in data["shards"]:
        entry.pop("data_version")  # as written before versions were recorded: version 1
    data["shards"] = data["shards"][:1]  # and one shard missing
    manifest.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=rf"data version 1 .* data version {DATA_VERSION}"):
        missing_shards(config)


def test_verify_prints_the_data_version_and_rejects_mixed_versions(tmp_path):
    """``rex data verify`` reports the data version; splits of two versions fail it."""
    config = make_all([*FINGERPRINT[:6], "shard_size=3", "splits.cf=0"], tmp_path / "d")
    report = _verify(argparse.Namespace(directory=config.output))
    assert report["data_version"] == DATA_VERSION
    manifest = Path(config.output) / "train" / MANIFEST
    data = json.loads(manifest.read_text())
    data["shards"][0]["data_version"] = 1
    manifest.write_text(json.dumps(data))
    with pytest.raises(RexError, match=r"mixes shards of data versions \(train: 1; "):
        _verify(argparse.Namespace(directory=config.output))


def test_a_failed_question_is_redrawn_on_the_same_test_instance(tmp_path):
    """A CF question without a counterfactual draws another on the same instance, counted."""
    config = make_all(REDRAW, tmp_path / "d")
    test_seeds = set(instance_seeds(config, "test", 0))
    samples = list(iter_dataset(Path(config.output) / "cf"))
    assert len(samples) == 10
    assert {s.meta["seed"] for s in samples} == test_seeds  # none replaced
    redrawn = [s for s in samples if s.meta.get("redraws")]
    assert [s.meta["redraws"] for s in redrawn] == [1]
    card = write_card(config).read_text()
    assert "1 sample(s) needed another question on the same instance (1 redraws in all)" in card
    assert "0 test instance(s) were replaced" in card


def test_card_shows_empty_splits_as_empty_and_a_relative_output(tmp_path):
    """A card prints no 0 % ratios for an empty split and no machine's absolute output."""
    config = make_all(REDRAW, tmp_path / "d")
    card = write_card(config).read_text()
    assert "| train | — | — | — |" in card
    assert str(tmp_path) not in card
    assert "output: '.../d'" in card
    assert "| train | 0 | 0 | 0 | 0 | — | — |" in card
    assert f"Made by data version {DATA_VERSION}" in card


def test_a_checkout_is_dirty_for_changed_code_and_clean_for_changed_records(tmp_path):
    """checkout_commit adds +dirty for a changed tracked file, not one under results/ or models/."""
    import subprocess

    from pipeline.dataset.provenance import checkout_commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    assert checkout_commit(tmp_path) == "unknown"  # not a checkout
    git("init", "-q")
    for name in ("code.py", "results/card.md", "models/model.json"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("first\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    head = checkout_commit(tmp_path)
    assert len(head) == 40 and not head.endswith("+dirty")
    (tmp_path / "results" / "card.md").write_text("a card published by a run\n")
    (tmp_path / "models" / "model.json").write_text("{}\n")
    (tmp_path / "notes.txt").write_text("untracked\n")
    assert checkout_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("changed\n")
    assert checkout_commit(tmp_path) == f"{head}+dirty"
