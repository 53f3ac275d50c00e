"""Dataset generation: configs fail loudly, shards are deterministic, reruns resume."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.dataset.config import ConfigError, load_config
from pipeline.dataset.samples import instance_seeds, make_shard, missing_shards, save_shard
from pipeline.dataset.shards import iter_dataset, read_manifest, shard_name, verify
from tests.pipeline.conftest import CF_TSPTW

SMALL = [
    "problem=cvrp",
    "customers=8",
    "splits.train=6",
    "splits.val=2",
    "splits.test=2",
    "splits.cf=2",
    "shard_size=3",
    "route_solver.options.solution_limit=30",
]


@pytest.mark.parametrize("path", sorted(Path("configs/data").glob("*.yaml")))
def test_shipped_configs_load(path):
    """Paper-size training splits, except the 32K comparison sets of another label rule."""
    config = load_config(path)
    assert config.splits.train == (32000 if path.stem.endswith("_reference") else 128000)
    assert config.problem in path.stem and config.check() is config


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["problem=tsptw", "splits.trian=3"], "key 'splits.trian'"),
        (["problem=vrp"], "problem='vrp': expected one of"),
        (["problem=tsptw", "customers=abc"], "key 'customers'"),
        (["problem=tsptw", "splits.cf=500"], "splits.cf=500: at most splits.test=100"),
        (["problem=tsptw", "annotator=magic"], "annotator='magic'"),
        (["problem=cvrp", "cvrp_kept=all"], "cvrp_kept='all': expected one of"),
        (["problem=pctsptw", "pctsptw_compared=cvrp"], "pctsptw_compared='cvrp': expected one of"),
        (["problem=tsptw", "route_solver.name=gurobi"], "route_solver.name='gurobi'"),
        (
            ["problem=tsptw", "annotator=lkh", "annotator_options.trials=5"],
            r"annotator_options=\{'trials': 5\}: not options of the lkh annotator",
        ),
        (
            ["problem=tsptw", "annotator=lkh", "annotator_options.initial_period=0"],
            "initial_period must be a positive integer",
        ),
        (
            ["problem=tsptw", "annotator=lkh", "annotator_options.candidate_set=nearest"],
            "candidate_set must be one of alpha, popmusic, got 'nearest'",
        ),
        ([], "problem"),
    ],
)
def test_bad_config_names_the_key(overrides, message):
    """A misspelt key or a bad value in a dataset config names the key and what was expected."""
    with pytest.raises(ConfigError, match=message):
        load_config(None, overrides)


def test_seeds_are_contiguous_over_splits():
    """Instance seeds run on from split to split, with no gap or overlap."""
    config = load_config(None, SMALL)
    assert instance_seeds(config, "train", 1) == [1237, 1238, 1239]
    assert instance_seeds(config, "val", 0) == [1240, 1241]
    assert instance_seeds(config, "test", 0) == [1242, 1243]


def test_shards_are_pure_functions_of_config_and_index(tmp_path):
    """Shards made in another order are the same bytes: each is a function of config and index."""
    config = load_config(None, [*SMALL, f"output={tmp_path}/a"])
    other = load_config(None, [*SMALL, f"output={tmp_path}/b"])
    for split, index in reversed(missing_shards(config)):  # a different order than `a`
        save_shard(other, make_shard(other, split, index))
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index))
    for split in ("train", "val", "test", "cf"):
        a, b = read_manifest(tmp_path / "a" / split), read_manifest(tmp_path / "b" / split)
        assert {k: v.sha256 for k, v in a.items()} == {k: v.sha256 for k, v in b.items()}
        assert verify(tmp_path / "a" / split).ok
    assert sum(1 for _ in iter_dataset(tmp_path / "a" / "train")) == 6
    cf = list(iter_dataset(tmp_path / "a" / "cf"))
    assert len(cf) == 2 and all("question" in s.meta for s in cf)


@pytest.mark.slow
def test_main_job_resumes_and_recomputes_only_missing_shards(tmp_path):
    """A rerun of the dataset job makes only the missing shards, the same bytes as before."""
    out = tmp_path / "ds"
    command = [sys.executable, "jobs/make_dataset.py", "--no-ray", *SMALL, f"output={out}"]
    first = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert first["shards_made"] == 5 and all(first["verified"].values())
    kept = (out / "train" / shard_name(0)).read_bytes()
    victim = out / "train" / shard_name(1)
    original = victim.read_bytes()
    victim.unlink()  # as if the driver died before this shard was complete ...
    manifest = json.loads((out / "train" / "manifest.json").read_text())
    manifest["shards"] = [e for e in manifest["shards"] if e["name"] != shard_name(1)]
    (out / "train" / "manifest.json").write_text(json.dumps(manifest))  # ... and listed
    second = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert second["shards_made"] == 1 and all(second["verified"].values())
    card = (out / "README.md").read_text()  # the dataset card counts what is there
    assert (
        "| train | 2 | 6 |" in card
        and "capacity" in card
        and (out / "class_ratio_train.png").exists()
    )
    assert victim.read_bytes() == original and (out / "train" / shard_name(0)).read_bytes() == kept


@pytest.mark.slow
def test_a_killed_driver_resumes_without_loss_or_duplicates(tmp_path):
    """SIGKILL the job after its first shard; the rerun completes the exact counts."""
    import signal
    import time

    out = tmp_path / "ds"
    overrides = [*SMALL, "splits.train=12", "shard_size=2", f"output={out}"]
    command = [sys.executable, "jobs/make_dataset.py", "--no-ray", *overrides]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not read_manifest(out / "train"):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    made_before = len(read_manifest(out / "train"))
    assert 1 <= made_before < 6  # killed part-way
    rerun = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert rerun["shards_made"] == 9 - made_before and all(rerun["verified"].values())
    keys = [s.key for s in iter_dataset(out / "train")]
    assert len(keys) == 12 and len(set(keys)) == 12


def test_cf_split_keeps_best_effort_counterfactuals_labelled_on_visited(tmp_path):
    """Skipping counterfactuals are kept, their skipped customers stored, labels cover visits."""
    config = load_config(None, [*CF_TSPTW, f"output={tmp_path}"])
    result = make_shard(config, "cf", 0)
    skipping = [s for s in result.samples if s.meta["skipped"]]
    assert skipping, "expected at least one best-effort counterfactual among 12 TSPTW-10 draws"
    assert not any("skips customers" in reason for _, reason in result.rejected)
    for sample in skipping:
        visited = {v for r in sample.routes for v in r} - {0}
        assert visited.isdisjoint(sample.meta["skipped"])
        assert len(visited) + len(sample.meta["skipped"]) == sample.instance.customers
        assert [len(x) for x in sample.labels] == [len(r) - 1 for r in sample.routes]


def test_cf_split_can_keep_only_all_customer_counterfactuals(tmp_path):
    """skipping=reject: a question whose counterfactual skips customers is asked again."""
    config = load_config(None, [*CF_TSPTW, "counterfactual.skipping=reject", f"output={tmp_path}"])
    result = make_shard(config, "cf", 0)
    assert all(not s.meta["skipped"] for s in result.samples)
    assert any(s.meta.get("redraws", 0) > 0 for s in result.samples)


def test_audit_counts_agreement_with_exact_labels_in_manifest_and_card(tmp_path):
    """LKH labels audited by exact: counts in the manifest entry, agreement in the card."""
    from pipeline.dataset.card import audit_summary, write_card

    config = load_config(
        None,
        [
            *SMALL[:-1],
            "problem=tsptw",
            "annotator=lkh",
            "audit.fraction=0.5",
            "audit.min_routes=0",
            "route_solver.options.solution_limit=30",
            f"output={tmp_path}",
        ],
    )
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index))
    entry = read_manifest(tmp_path / "train")[shard_name(0)]
    assert entry.audit["annotator"] == "exact" and entry.audit["samples"] == 2  # ceil(0.5 * 3)
    edges = sum(map(sum, entry.audit["confusion"]))
    assert edges == 2 * 9  # two TSPTW-8 routes of 9 edges each
    summary = audit_summary(config)
    assert 0.9 <= summary.agreement <= 1.0
    card = write_card(config).read_text()
    assert "## Label quality" in card and "re-labelled by `exact`" in card


def test_card_keeps_a_manifest_summary_of_seeds_sizes_and_audit(tmp_path):
    """manifest_summary.json, written with the card, adds up every split's manifest."""
    from pipeline.dataset.card import write_card

    config = load_config(
        None,
        [*SMALL, "annotator=lkh", "audit.fraction=0.5", "audit.min_routes=0", f"output={tmp_path}"],
    )
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index))
    write_card(config)
    kept = json.loads((tmp_path / "manifest_summary.json").read_text())
    assert set(kept) == {"train", "val", "test", "cf"}
    train = kept["train"]
    entries = read_manifest(tmp_path / "train").values()
    assert (train["shards"], train["samples"]) == (2, 6)
    assert train["bytes"] == sum(e.bytes for e in entries) > 0
    assert train["seeds"] == [config.seed, config.seed + 5]  # train's seeds come first
    assert kept["val"]["seeds"] == [config.seed + 6, config.seed + 7]
    assert train["config_hashes"] == [config.hash()]
    assert train["audited_routes"] == sum(e.audit["routes"] for e in entries) > 0
    confusion = np.sum([e.audit["confusion"] for e in entries], axis=0)
    assert train["audit_confusion"] == confusion.tolist()
    assert train["rejected"] == 0


def test_the_default_kept_rule_leaves_dataset_hashes_as_before_the_field(tmp_path):
    """Datasets made before ``cvrp_kept`` existed still resume: the default is not hashed."""
    import hashlib

    from omegaconf import OmegaConf

    config = load_config(None, SMALL)
    data = OmegaConf.to_container(OmegaConf.structured(config), resolve=True)
    for key in ("output", "cvrp_kept", "pctsptw_compared", "annotator_options"):
        data.pop(key)
    for key in ("shard_stride", "goal", "goal_note"):
        data["audit"].pop(key)
    before = hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
    assert config.hash() == before
    assert load_config(None, [*SMALL, "cvrp_kept=reference"]).hash() != before
    assert load_config(None, [*SMALL, "pctsptw_compared=pctsp"]).hash() != before
    assert load_config(None, [*SMALL, "audit.shard_stride=2"]).hash() != before
    lkh = load_config(None, [*SMALL, "annotator=lkh"]).hash()
    assert (
        load_config(None, [*SMALL, "annotator=lkh", "annotator_options.max_trials=5"]).hash() != lkh
    )


def test_reference_pctsptw_rule_labels_records_and_cards_the_dataset(tmp_path):
    """A pctsptw_compared=pctsp dataset: LKH + PyVRP labels audited by the exact PCTSP, each
    record names the rule, the card says it, and the exact baseline labels by it too."""
    from pipeline.dataset.card import audit_summary, write_card
    from pipeline.table1.evaluation import annotator_row
    from rex.annotate import annotate, make_annotator

    overrides = [
        "problem=pctsptw",
        "customers=8",
        "splits.train=3",
        "splits.val=0",
        "splits.test=3",
        "splits.cf=0",
        "shard_size=3",
        "route_solver.name=pyvrp",
        "route_solver.options={iterations: 50}",
        "annotator=lkh",
        "audit.annotator=exact",
        "audit.fraction=1.0",
        "pctsptw_compared=pctsp",
        f"output={tmp_path}",
    ]
    config = load_config(None, overrides)
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index))
    samples = [s for split in ("train", "test") for s in iter_dataset(tmp_path / split)]
    reference = make_annotator("exact", pctsptw_compared="pctsp")
    for sample in samples:
        assert sample.meta["pctsptw_compared"] == "pctsp"
        assert sample.labels == annotate(sample.instance, sample.routes, reference).labels
    entry = read_manifest(tmp_path / "train")[shard_name(0)]
    assert entry.audit["annotator"] == "exact" and entry.audit["samples"] == 3
    assert audit_summary(config).agreement == pytest.approx(1.0)
    assert "PCTSPTW compared with the PCTSP" in write_card(config).read_text()
    test = [s for s in samples if s.meta["seed"] >= config.seed + 3]
    assert annotator_row("exact", test, "test", 3).macro_f1 == pytest.approx(1.0)


def test_reference_kept_rule_labels_records_and_cards_the_dataset(tmp_path):
    """A cvrp_kept=reference dataset: its labels are the reference rule's, each record says so,
    the card names it, and the annotator baselines of evaluation label by it too."""
    from pipeline.dataset.card import write_card
    from pipeline.table1.evaluation import annotator_row
    from rex.annotate import annotate, make_annotator

    config = load_config(
        None, [*SMALL, "cvrp_kept=reference", "annotator=exact", f"output={tmp_path}"]
    )
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index))
    samples = [s for split in ("train", "val", "test") for s in iter_dataset(tmp_path / split)]
    reference = make_annotator("exact", kept_rule="reference")
    differs = []
    for sample in samples:
        assert sample.meta["cvrp_kept"] == "reference"
        assert sample.labels == annotate(sample.instance, sample.routes, reference).labels
        differs.append(sample.labels != annotate(sample.instance, sample.routes, "exact").labels)
    assert any(differs)  # rex's rule would have labelled some of these routes otherwise
    cf = list(iter_dataset(tmp_path / "cf"))
    assert all(s.meta["cvrp_kept"] == "reference" for s in cf)
    assert "CVRP kept set: the reference code's" in write_card(config).read_text()
    row = annotator_row("exact", samples, "test", 2)
    assert row.macro_f1 == pytest.approx(1.0)  # the baseline labels by the samples' rule
    plain = load_config(None, [*SMALL, "annotator=exact", f"output={tmp_path / 'plain'}"])
    shard = make_shard(plain, "test", 0)
    assert all("cvrp_kept" not in s.meta for s in shard.samples)


def test_audit_size_covers_one_percent_and_the_minimum_routes():
    """Each shard audits its share of routes, and a split reaches the minimum routes in all."""
    from pipeline.dataset.samples import audit_size

    config = load_config(None, ["problem=tsptw", "splits.train=128000", "shard_size=250"])
    assert audit_size(config, "train", 250) == 3  # 1 % of 250, rounded up
    config = load_config(None, ["problem=tsptw", "splits.val=10000", "shard_size=250"])
    assert audit_size(config, "val", 250) == 5  # 200 routes over 40 shards


def test_a_shard_stride_audits_every_kth_shard_and_still_the_minimum_routes():
    """audit.shard_stride=4: shards 0, 4, 8, ... audited, the split's minimum kept."""
    from pipeline.dataset.samples import audit_size, shard_count

    config = load_config(
        None, ["problem=cvrp", "splits.train=128000", "splits.val=10000", "audit.shard_stride=4"]
    )
    train = [audit_size(config, "train", 100, i) for i in range(shard_count(config, "train"))]
    assert train[:8] == [1, 0, 0, 0, 1, 0, 0, 0] and sum(train) == 320  # 1 % of 320 shards
    val = [audit_size(config, "val", 100, i) for i in range(shard_count(config, "val"))]
    assert val[:4] == [8, 0, 0, 0] and sum(val) == 200  # 200 routes over 25 audited shards
    odd = load_config(None, ["problem=cvrp", "splits.val=1000", "audit.shard_stride=3"])
    assert sum(audit_size(odd, "val", 100, i) for i in range(10)) >= 200  # shards 0, 3, 6, 9


def test_a_strided_audit_labels_only_its_shards_and_says_so_in_the_card(tmp_path):
    """A real dataset with shard_stride=2: train shard 0 audited, shard 1 not; the card says which."""
    from pipeline.dataset.card import audit_summary, write_card
    from tests.pipeline.dataset.test_provenance import make_all

    audit = ["audit.fraction=0.5", "audit.min_routes=0", "audit.shard_stride=2"]
    config = make_all([*SMALL, "annotator=lkh", *audit], tmp_path)
    entries = read_manifest(tmp_path / "train")
    assert entries[shard_name(0)].audit["samples"] == 2 and entries[shard_name(1)].audit is None
    assert audit_summary(config).edges > 0
    assert "50 % of every 2nd shard's routes" in write_card(config).read_text()


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["audit.fraction=2"], "audit.fraction=2.0"),
        (["audit.min_agreement=-1"], "audit.min_agreement"),
        (["audit.shard_stride=0"], "audit.shard_stride=0: expected a positive integer"),
        (["audit.min_agreement=0.98", "audit.goal=0.9"], r"audit.goal=0.9: expected a share in"),
        (["audit.min_agreement=0.98", "audit.goal=0.995"], "say why in audit.goal_note"),
        (["counterfactual.skipping=maybe"], "counterfactual.skipping='maybe'"),
        (["route_solver.options.time_limit=5"], "time_limit: null"),
    ],
)
def test_bad_scale_options_name_the_key(overrides, message):
    """Bad audit, counterfactual and solver options are refused naming the key."""
    with pytest.raises(ConfigError, match=message):
        load_config(None, ["problem=tsptw", *overrides])


def test_an_audit_goal_and_its_note_leave_the_config_hash_as_it_was():
    """The goal only changes what the card says, so shards made without it still resume."""
    plain = load_config(None, ["problem=tsptw"])
    with_goal = load_config(
        None, ["problem=tsptw", "audit.goal=0.999", "audit.goal_note=labels are heuristic"]
    )
    assert with_goal.hash() == plain.hash()
    assert load_config(None, ["problem=tsptw", "audit.min_agreement=0.99"]).hash() != plain.hash()


def test_an_output_holding_another_config_is_refused(tmp_path):
    """An output folder with another config's shards is refused, naming its config hash."""
    config = load_config(None, [*SMALL, f"output={tmp_path}"])
    save_shard(config, make_shard(config, "val", 0))
    other = load_config(None, [*SMALL, "seed=99", f"output={tmp_path}"])
    with pytest.raises(ConfigError, match="holds shards of config hash"):
        missing_shards(other)


def test_a_sample_the_audit_cannot_label_is_recorded_and_the_next_audited(tmp_path):
    """An audit solve that fails names its sample and reason; the shard's next sample is audited."""
    import dataclasses

    from pipeline.dataset.card import AuditSummary, _audit_failure_lines
    from pipeline.dataset.samples import ShardTools, _with_audit
    from rex.annotate import make_annotator
    from rex.solvers import ExactSolver

    def config(customers):
        return load_config(
            None,
            [*SMALL[:-1], "problem=tsptw", f"customers={customers}", "annotator=lkh",
             "audit.fraction=0.5", "audit.min_routes=0", "route_solver.options.solution_limit=30",
             f"output={tmp_path / str(customers)}"],
        )  # fmt: skip

    small, big = config(5), config(10)
    small_samples = make_shard(small, "train", 0).samples
    hard = make_shard(big, "train", 0).samples[0]
    shard = dataclasses.replace(
        make_shard(small, "train", 0), samples=[hard, *small_samples[:2]], audit=None
    )
    auditor = make_annotator("exact")
    # brute force up to 6 free customers, CP-SAT above with no time to prove: 10 customers fail
    auditor.tsp = ExactSolver(brute_force_max=6, dp_max=0, time_limit=1e-6)
    tools = dataclasses.replace(ShardTools.for_config(small), auditor=auditor)
    audit = _with_audit(small, shard, tools).audit
    assert audit["samples"] == 2 and audit["routes"] == 2  # ceil(0.5 * 3), the two small ones
    assert [f["key"] for f in audit["failed"]] == [hard.key]
    assert "exact failed" in audit["failed"][0]["reason"]
    summary = AuditSummary("exact", 2, 12, np.eye(2, dtype=int) * 6, ("a", "b"),
                           ((hard.key, audit["failed"][0]["reason"]),))  # fmt: skip
    (line,) = [text for text in _audit_failure_lines(summary) if text]
    assert line.startswith("1 sample(s) could not be labelled by `exact`") and hard.key in line
