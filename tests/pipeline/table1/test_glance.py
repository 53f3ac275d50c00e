"""The README's results at a glance are the committed tables' figures, rewritten by jobs/glance.py."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from pipeline.table1.glance import END, START, glance_block, glance_readme, table_figures
from rex.errors import RexError


def test_the_readme_quotes_the_committed_tables():
    """README.md's glance block is what the committed tables give (jobs/glance.py --check)."""
    done = subprocess.run(
        [sys.executable, "jobs/glance.py", "--check"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr


def test_a_table_row_becomes_a_cell_with_the_papers_figure_and_bold_where_it_reaches_it():
    """Cells read each table's actual and paper columns; a classifier at the paper is bold."""
    figures = table_figures("results/table1/cvrp20/table1.md")
    assert figures["ec_ce"][0] == "91.4"
    block = glance_block("results/table1", 20)
    assert block is not None and block[0] == "| N = 20 | TSPTW | PCTSP | PCTSPTW ‡ | CVRP † |"
    (ce,) = [line for line in block if line.startswith("| EC_ce |")]
    assert ce.endswith(f"| **{figures['ec_ce'][0]}** ({figures['ec_ce'][1]}) |")
    (exact,) = [line for line in block if line.startswith("| exact annotator |")]
    assert "(" not in exact  # the paper has no exact annotator


def test_a_size_appears_with_its_first_table_and_missing_cells_are_dashes(tmp_path):
    """An N = 50 block appears once one N = 50 table exists; the other problems' cells are —."""
    results = tmp_path / "table1"
    (results / "tsptw20").mkdir(parents=True)
    shutil.copy("results/table1/tsptw20/table1.md", results / "tsptw20")
    assert glance_block(results, 50) is None
    (results / "tsptw50").mkdir()
    (results / "tsptw50" / "table1.md").write_text(
        "| method | actual | paper | vs paper (pp) |\n|---|---|---|---|\n"
        "| ec_ce | 93.5 | 93.1 | +0.4 |\n| exact | 100.0 | — | — |\n"
    )
    block = glance_block(results, 50)
    assert "| EC_ce | **93.5** (93.1) | — | — | — |" in block
    assert (
        "| EC_scbce | — | — | — | — |" in block
        and "| exact annotator | 100.0 | — | — | — |" in block
    )


def test_the_glance_keeps_what_stands_outside_the_markers_and_a_missing_marker_is_named():
    """glance_readme changes only the block between the markers; without them it says which."""
    text = f"# kept\n\n{START}\nold table\n{END}\n\nkept too\n"
    new = glance_readme(text, "results/table1")
    assert new.startswith(f"# kept\n\n{START}\n| N = 20 |") and new.endswith(f"{END}\n\nkept too\n")
    assert glance_readme(new, "results/table1") == new  # current: unchanged
    with pytest.raises(RexError, match="expected the markers"):
        glance_readme("# no markers\n", "results/table1")


def test_a_readme_that_is_not_there_is_named_in_one_line(tmp_path):
    """jobs/glance.py --readme on a missing file: exit 2 and one line naming it, no traceback."""
    absent = tmp_path / "README.md"
    done = subprocess.run(
        [sys.executable, "jobs/glance.py", "--readme", str(absent)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and str(absent) in done.stderr
