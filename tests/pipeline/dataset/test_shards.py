"""Shards: atomic, deterministic, verified; corrupted shards are named; WebDataset reads them."""

from __future__ import annotations

import json

import pytest
import webdataset as wds

from pipeline.dataset.shards import (
    MANIFEST,
    Sample,
    ShardError,
    iter_dataset,
    read_manifest,
    require_splits,
    shard_name,
    verify,
    write_shard,
)
from rex.annotate import annotate
from rex.cli import main
from rex.problems import generate
from rex.solvers import OrToolsSolver
from tests.pipeline.conftest import run_job_watching_torch

SOLVER = OrToolsSolver(time_limit=None, solution_limit=30)


def make_samples(problem: str, seeds) -> list[Sample]:
    samples = []
    for seed in seeds:
        inst = generate(problem, 8, seed)
        sol = SOLVER.solve(inst)
        labels = annotate(inst, sol, "exact")
        meta = {"seed": seed, "solver": sol.solver, "annotator": labels.annotator}
        samples.append(Sample(f"seed-{seed:08d}", inst, sol.routes, labels.labels, meta))
    return samples


@pytest.fixture(scope="module")
def cvrp_samples():
    return make_samples("cvrp", range(6))


def test_round_trip_through_a_shard(tmp_path, cvrp_samples):
    """Samples written to a shard read back equal, in order, with no temporary file left."""
    entry = write_shard(tmp_path, 0, cvrp_samples, "cfg1")
    assert entry.samples == 6 and (entry.first_seed, entry.last_seed) == (0, 5)
    back = list(iter_dataset(tmp_path))
    assert [s.key for s in back] == [s.key for s in cvrp_samples]
    for a, b in zip(back, cvrp_samples, strict=True):
        assert a.instance.same_as(b.instance) and a.routes == b.routes and a.labels == b.labels
        assert a.meta == b.meta
    assert not list(tmp_path.glob(".*tmp"))


def test_a_write_interrupted_midway_leaves_no_partial_shard(tmp_path, cvrp_samples, monkeypatch):
    """Ctrl-C while a shard is written removes its temporary file and keeps the shards before."""
    from pipeline.dataset import shards

    write_shard(tmp_path, 0, cvrp_samples, "cfg")
    encode, calls = shards.encode_sample, []

    def interrupted(sample):
        calls.append(sample.key)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return encode(sample)

    monkeypatch.setattr(shards, "encode_sample", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_shard(tmp_path, 1, cvrp_samples, "cfg")
    assert len(calls) == 3
    assert not list(tmp_path.glob(".*tmp")) and not (tmp_path / shard_name(1)).exists()
    assert list(read_manifest(tmp_path)) == [shard_name(0)]
    assert verify(tmp_path).ok


def test_same_samples_give_byte_identical_shards(tmp_path, cvrp_samples):
    """The same samples make byte-identical shards."""
    first = write_shard(tmp_path / "a", 0, cvrp_samples, "cfg")
    again = write_shard(tmp_path / "b", 0, make_samples("cvrp", range(6)), "cfg")
    assert first.sha256 == again.sha256
    assert (tmp_path / "a" / shard_name(0)).read_bytes() == (
        tmp_path / "b" / shard_name(0)
    ).read_bytes()


def test_webdataset_reads_the_shards(tmp_path, cvrp_samples):
    """WebDataset itself reads the shards, keys and routes as written."""
    write_shard(tmp_path, 0, cvrp_samples, "cfg")
    dataset = wds.WebDataset(str(tmp_path / shard_name(0)), shardshuffle=False)
    rows = list(dataset)
    assert [r["__key__"] for r in rows] == [s.key for s in cvrp_samples]
    assert json.loads(rows[0]["routes.json"]) == [list(r) for r in cvrp_samples[0].routes]


def test_verify_names_truncated_altered_and_missing_shards(tmp_path, cvrp_samples):
    """verify names each truncated, altered and missing shard."""
    for i in range(3):
        write_shard(tmp_path, i, cvrp_samples[2 * i : 2 * i + 2], "cfg")
    assert verify(tmp_path).ok and len(read_manifest(tmp_path)) == 3
    truncated = tmp_path / shard_name(0)
    truncated.write_bytes(truncated.read_bytes()[:-700])
    altered = tmp_path / shard_name(1)
    data = bytearray(altered.read_bytes())
    data[600] ^= 0xFF
    altered.write_bytes(bytes(data))
    (tmp_path / shard_name(2)).unlink()
    report = verify(tmp_path)
    assert not report.ok
    text = "\n".join(report.problems)
    assert f"{shard_name(0)}: " in text and "truncated" in text
    assert f"{shard_name(1)}: sha256 differs" in text
    assert f"{shard_name(2)}: missing" in text


def test_rex_data_commands(tmp_path, cvrp_samples, capsys):
    """rex data verify and stats report a split, and a corrupted shard fails verify."""
    write_shard(tmp_path, 0, cvrp_samples, "cfg")
    assert main(["data", "verify", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["shards"] == {tmp_path.name: 1}
    assert main(["data", "stats", str(tmp_path)]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["samples"] == 6 and stats["problems"] == {"cvrp": 6}
    assert sum(stats["class_ratio"].values()) == pytest.approx(1.0)
    (tmp_path / shard_name(0)).write_bytes(b"junk")
    assert main(["data", "verify", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert shard_name(0) in err and err.count("\n") == 1


def test_a_quick_verify_checks_bytes_and_skips_decoding(tmp_path, cvrp_samples, capsys):
    """``--quick`` checks sizes and sha256 only: a wrong sample count passes it, not the full one."""
    for i in range(3):
        write_shard(tmp_path, i, cvrp_samples[2 * i : 2 * i + 2], "cfg")
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    manifest["shards"][1]["samples"] = 5  # bytes unchanged, count wrong: only decoding sees it
    (tmp_path / MANIFEST).write_text(json.dumps(manifest))
    calls = []
    quick = verify(tmp_path, decode=False, on_shard=lambda done, total: calls.append((done, total)))
    assert quick.ok and calls == [(1, 3), (2, 3), (3, 3)]
    assert verify(tmp_path).problems == (f"{shard_name(1)}: 2 samples, manifest says 5",)
    assert main(["data", "verify", "--quick", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["checked"] == "sizes and sha256 (--quick)"
    (tmp_path / shard_name(2)).write_bytes(b"junk")
    assert main(["data", "verify", "--quick", str(tmp_path)]) == 2
    assert f"{shard_name(2)}: 4 bytes" in capsys.readouterr().err


def test_rex_data_commands_take_a_dataset_root_and_check_every_split(
    tmp_path, cvrp_samples, capsys
):
    """rex data verify and stats check each split of a dataset root; a non-dataset is exit 2."""
    for split in ("train", "test"):
        write_shard(tmp_path / split, 0, cvrp_samples, "cfg")
    assert main(["data", "verify", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["shards"] == {"train": 1, "test": 1}
    assert main(["data", "stats", str(tmp_path)]) == 0
    assert set(json.loads(capsys.readouterr().out)["splits"]) == {"train", "test"}
    assert main(["data", "verify", str(tmp_path / "nothing")]) == 2
    assert "not a dataset" in capsys.readouterr().err


def test_rex_data_stats_refuses_an_altered_shard(tmp_path, cvrp_samples, capsys):
    """A flipped byte in a label changes the class ratio: stats must refuse, not report it."""
    write_shard(tmp_path, 0, cvrp_samples, "cfg")
    path = tmp_path / shard_name(0)
    data = bytearray(path.read_bytes())
    at = data.index(b"labels.json") + 512 + 3  # inside the first labels member's payload
    data[at] ^= 0x01
    path.write_bytes(bytes(data))
    assert main(["data", "stats", str(tmp_path)]) == 2
    assert "does not match its manifest" in capsys.readouterr().err


def test_a_manifest_mixing_two_configs_fails_verification(tmp_path, cvrp_samples):
    """Shards of two configs in one split fail verification."""
    write_shard(tmp_path, 0, cvrp_samples[:3], "config-a")
    write_shard(tmp_path, 1, cvrp_samples[3:], "config-b")
    report = verify(tmp_path)
    assert not report.ok and "shards of 2 configs mixed" in report.problems[0]


def test_corrupted_manifest_and_unreadable_shard_are_errors(tmp_path, cvrp_samples):
    """A corrupted manifest and a shard of no samples are errors saying so."""
    write_shard(tmp_path, 0, cvrp_samples[:2], "cfg")
    (tmp_path / MANIFEST).write_text("{broken")
    with pytest.raises(ShardError, match=r"manifest .* is corrupted"):
        read_manifest(tmp_path)
    with pytest.raises(ShardError, match="would be empty"):
        write_shard(tmp_path, 1, [], "cfg")


def test_require_splits_names_the_first_split_without_shards(tmp_path, cvrp_samples):
    """train made, val missing: the check names val; with every split asked for there, none."""
    write_shard(tmp_path / "train", 0, cvrp_samples, "cfg")
    require_splits(tmp_path, ("train",))
    with pytest.raises(ShardError, match=rf"{tmp_path / 'val'}: no shards"):
        require_splits(tmp_path, ("train", "val", "test"))


@pytest.mark.parametrize(
    ("job", "args", "split"),
    [
        ("train.py", ["--model", "configs/model/ec_ce.yaml"], "train"),
        ("table1.py", ["--out", "table"], "test"),
    ],
    ids=["train", "table1"],
)
def test_a_job_given_a_missing_dataset_says_so_before_importing_torch(tmp_path, job, args, split):
    """jobs/train.py and jobs/table1.py refuse a missing dataset in one line, torch unloaded."""
    argv = [f"jobs/{job}", "--data", str(tmp_path / "none"), *args]
    code, torch_loaded, err = run_job_watching_torch(argv)
    assert (code, torch_loaded) == (2, False), err
    assert f"{tmp_path / 'none' / split}: no shards" in err and len(err.strip().splitlines()) == 1
