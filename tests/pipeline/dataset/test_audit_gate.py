"""The audit gate: a dataset job stops once its labels can no longer pass the audit."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pipeline.dataset.audit_gate import MIN_EDGES, AuditGate, agreement_upper_bound
from pipeline.dataset.config import load_config
from pipeline.dataset.samples import missing_shards

# first-solution OR-Tools labels of TSPTW-8 routes agree with exact ones on about 80 % of the
# edges: every route audited, 16 shards of 25 instances (about 225 edges each)
WEAK = [
    "problem=tsptw",
    "customers=8",
    "splits.train=400",
    "splits.val=0",
    "splits.test=0",
    "splits.cf=0",
    "shard_size=25",
    "route_solver.name=pyvrp",
    "route_solver.options={iterations: 20}",
    "annotator=ortools",
    "annotator_options={solution_limit: 1, time_limit: null}",
    "audit.fraction=1.0",
]


def test_the_bound_is_above_the_observed_share_and_tightens_with_edges():
    """Wilson's bound lies above the share seen and closes in on it as edges accumulate."""
    loose, tight = agreement_upper_bound(970, 1000), agreement_upper_bound(9700, 10000)
    assert 0.97 < tight < loose < 1.0
    assert agreement_upper_bound(0, 0) == 1.0 and agreement_upper_bound(50, 50) == pytest.approx(1)


@pytest.mark.parametrize(
    ("same", "edges", "stops"),
    [
        (1900, 1999, False),  # too few edges to judge, however bad
        (1950, 2000, True),  # 97.5 %: cannot reach 99.5 %
        (1990, 2000, False),  # 99.5 %: on target
        (1980, 2000, False),  # 99.0 %, 2,000 edges: still within reach
        (99_000, 100_000, True),  # 99.0 %, 100,000 edges: no longer
    ],
)
def test_the_gate_stops_only_when_the_threshold_is_out_of_reach(same, edges, stops):
    """The verdict names the figures when it stops and is None while the target is in reach."""
    gate = AuditGate(0.995, same, edges)
    verdict = gate.verdict()
    assert (verdict is not None) == stops
    if stops:
        assert f"{100 * same / edges:.2f} %" in verdict and "99.50 %" in verdict
    assert MIN_EDGES == 2000


def test_a_shard_audit_adds_its_confusion_counts():
    """A shard's confusion matrix adds its diagonal to the agreeing edges; None adds nothing."""
    gate = AuditGate(0.995)
    gate.add({"confusion": [[30, 2], [3, 15]]})
    gate.add(None)
    assert (gate.same, gate.edges) == (45, 50)


@pytest.mark.slow
def test_a_job_whose_labels_cannot_pass_stops_early_and_keeps_its_shards(tmp_path):
    """Weak labels: the job exits 1 after a few shards with one line, the card shows the
    failing audit, and a rerun stops again before making anything."""
    out = tmp_path / "weak"
    command = [sys.executable, "jobs/make_dataset.py", "--no-ray", *WEAK, f"output={out}"]
    first = subprocess.run(command, capture_output=True, text=True)
    assert first.returncode == 1, first.stderr
    error = [line for line in first.stderr.splitlines() if line.startswith("make_dataset: error")]
    assert len(error) == 1 and "would fail its audit" in error[0]
    config = load_config(None, [*WEAK, f"output={out}"])
    left = len(missing_shards(config))
    assert 0 < left < 16 - 8  # stopped after at least MIN_EDGES, long before the end
    manifest = json.loads((out / "train" / "manifest.json").read_text())
    assert len(manifest["shards"]) == 16 - left  # every shard made is kept
    assert "FAILS the threshold 99.50 %" in (out / "README.md").read_text()
    second = subprocess.run(command, capture_output=True, text=True)
    assert second.returncode == 1 and "would fail its audit" in second.stderr
    assert len(missing_shards(config)) == left  # nothing more was made
