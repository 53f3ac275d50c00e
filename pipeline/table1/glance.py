"""The README's results at a glance: Table 1's main rows per size, read from the committed tables.

Each cell is a row of ``results/table1/<problem><N>/table1.md`` (its actual-route
macro-F1 and the paper's figure beside it), so the README quotes only what a table
holds; ``jobs/glance.py`` rewrites the README's block between :data:`START` and
:data:`END`, and a test fails when the two differ. A size gets its block once one
of its four tables exists; a cell whose table or row does not exist yet is ``—``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pipeline.markdown_section import replace_block
from rex.errors import RexError

START = "<!-- glance: written by jobs/glance.py from results/table1/*/table1.md -->"
END = "<!-- /glance -->"
MISSING = "—"


@dataclass(frozen=True)
class GlanceRow:
    """One row of the glance table.

    Attributes
    ----------
    label : str
        The row's name in the README.
    method : str
        The method's name in the tables (``ec_ce``, ``ortools``).
    classifier : bool
        A classifier row: its figure is bold where it reaches the paper's.
    paper : bool
        Whether the paper reports the method (the exact annotator it does not).
    """

    label: str
    method: str
    classifier: bool = True
    paper: bool = True


ROWS = (
    GlanceRow("EC_ce", "ec_ce"),
    GlanceRow("EC_scbce", "ec_scbce"),
    GlanceRow("EC_cbce (32K)", "ec_cbce"),
    GlanceRow("EC^-enc_scbce (32K)", "ec_minus_enc_scbce"),
    GlanceRow("EC^-dec_cbce (32K)", "ec_minus_dec_cbce"),
    GlanceRow("OR-Tools annotator", "ortools", classifier=False),
    GlanceRow("exact annotator", "exact", classifier=False, paper=False),
)

#: (column header, problem) in the README's order; the marks point to its footnotes
PROBLEMS = (("TSPTW", "tsptw"), ("PCTSP", "pctsp"), ("PCTSPTW ‡", "pctsptw"), ("CVRP †", "cvrp"))

SIZES = (20, 50)


def table_figures(path: str | Path) -> dict[str, tuple[str, str]]:
    """``method -> (actual, paper)`` as a committed ``table1.md`` prints them.

    Raises
    ------
    RexError
        When the file has no table with ``method``, ``actual`` and ``paper`` columns.
    """
    lines = Path(path).read_text().splitlines()
    for i, line in enumerate(lines):
        cells = _cells(line)
        if cells[:3] == ["method", "actual", "paper"]:
            rows = {}
            for row in lines[i + 2 :]:
                if not row.startswith("|"):
                    break
                method, actual, paper = _cells(row)[:3]
                rows[method] = (actual, paper)
            return rows
    raise RexError(f"{path}: no table with method, actual and paper columns")


def glance_block(results: str | Path, customers: int) -> list[str] | None:
    """The markdown table of one size (None when none of its tables exists yet)."""
    tables = [Path(results) / f"{problem}{customers}" / "table1.md" for _, problem in PROBLEMS]
    if not any(t.is_file() for t in tables):
        return None
    figures = [table_figures(t) if t.is_file() else {} for t in tables]
    lines = [
        f"| N = {customers} | " + " | ".join(header for header, _ in PROBLEMS) + " |",
        "|---" * (len(PROBLEMS) + 1) + "|",
    ]
    for row in ROWS:
        cells = [_cell(row, found.get(row.method)) for found in figures]
        lines.append(f"| {row.label} | " + " | ".join(cells) + " |")
    return lines


def glance_body(results: str | Path) -> str:
    """Every size's block, a blank line between them (what stands between the markers)."""
    blocks = [b for b in (glance_block(results, n) for n in SIZES) if b is not None]
    return "\n\n".join("\n".join(b) for b in blocks) + "\n"


def glance_readme(text: str, results: str | Path, name: str = "README") -> str:
    """``text`` (a README, called ``name`` in errors) with :func:`glance_body` between its
    markers.

    Raises
    ------
    RexError
        When the README lacks either marker.
    """
    return replace_block(text, START, END, glance_body(results), name)


def _cell(row: GlanceRow, figures: tuple[str, str] | None) -> str:
    if figures is None:
        return MISSING
    actual, paper = figures
    if not row.paper:
        return actual
    reaches = row.classifier and paper != MISSING and float(actual) >= float(paper)
    return f"{f'**{actual}**' if reaches else actual} ({paper})"


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]
