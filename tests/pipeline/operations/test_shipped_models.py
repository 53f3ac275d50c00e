"""The classifiers committed under models/: each loads by name, matches its row and passes its check."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.table1.glance import table_figures
from rex.model.shipped import shipped_dir, shipped_names

SHIPPED = shipped_names()


def test_at_least_one_classifier_is_shipped():
    """The repository ships weights, not only folders saying why there are none."""
    assert SHIPPED, "no models/<table>/<variant>/classifier.pt"


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_classifier_loads_by_name_and_is_its_rows_run(name):
    """``load_classifier(name)`` works; model.json's run and test figure are its Table-1 row's."""
    from rex.model import load_classifier

    table_name, variant = name.split("/")
    record = json.loads((shipped_dir(name) / "model.json").read_text())
    assert record["name"] == name
    model = load_classifier(name)
    assert model.trained_customers == record["customers"]
    table = Path("results/table1") / table_name
    if not (table / "table1.md").is_file():
        # an experiment ships a row once it is trained; its table follows its other rows
        pytest.skip(f"{table}/table1.md is not written yet: nothing to compare {name} with")
    run = json.loads((table / "runs" / variant / "run.json").read_text())
    assert run["run_id"] == record["run_id"]
    actual, _ = table_figures(table / "table1.md")[variant]
    assert float(actual) == round(100 * record["test_macro_f1"], 1)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_classifier_passes_its_check_on_its_first_test_shard(name, tmp_path):
    """``jobs/check_model.py --shards 1`` regenerates shard 0 and scores its recorded figure
    (skipped, as the check says, on a machine whose solvers make other bytes of it)."""
    done = subprocess.run(
        [sys.executable, "jobs/check_model.py", "--model", name, "--shards", "1",
         "--data", str(tmp_path / "data")],
        capture_output=True, text=True, timeout=900, check=False,
    )  # fmt: skip
    report = json.loads(done.stdout)
    if report["data_differs"]:  # the check's own verdict: other data, nothing said of the model
        pytest.skip(f"this machine regenerates other bytes for {report['data_differs']}")
    assert done.returncode == 0 and report["ok"], done.stderr[-2000:]
    (figures,) = report["macro_f1"].values()
    assert figures["recomputed"] == figures["recorded"]
