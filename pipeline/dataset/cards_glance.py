"""The README's table of an experiment's datasets, read from their committed cards.

One row per dataset the experiment declares, in its order: made (with its card's wall
time, pace, label agreement with the exact audit and class ratio beside the paper's) or not
made yet. Every figure is the card's own (``results/datasets/<name>/README.md``), so the
README says only what a card holds; ``jobs/glance.py`` rewrites the block between
:data:`START` and :data:`END` and a test fails when the two differ.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from pipeline.dataset.card import CARD
from pipeline.dataset.config import DataConfig
from pipeline.markdown_section import replace_block
from rex.errors import RexError

START = "<!-- datasets: written by jobs/glance.py from results/datasets/*/README.md -->"
END = "<!-- /datasets -->"

_MADE_IN = re.compile(r"Made in (?P<time>[^()]+?) of wall time.*?: (?P<pace>[\d.]+) instances")
_AGREEMENT = re.compile(r"Overall agreement (?P<share>[\d.]+) % on (?P<edges>\d+) edges")


@dataclass(frozen=True)
class CardFigures:
    """What a dataset's card says of it, as the card prints it.

    Attributes
    ----------
    wall_time, pace
        ``"17.9 h"`` and ``"2.43"`` (instances per second); None where the card gives no time.
    agreement, edges
        The labels' overall agreement with the audit (``"99.81"``, %) and the edges audited.
    ratios
        Class ratio (%, as printed) by split name, the paper's row under ``"paper"``.
    """

    wall_time: str | None
    pace: str | None
    agreement: str | None
    edges: int | None
    ratios: dict[str, list[str]]


def card_figures(path: str | Path) -> CardFigures:
    """Read a card's figures (:class:`CardFigures`).

    Raises
    ------
    RexError
        When ``path`` has no class-ratio table (not a dataset card).
    """
    text = Path(path).read_text()
    made, agreement = _MADE_IN.search(text), _AGREEMENT.search(text)
    return CardFigures(
        wall_time=made["time"] if made else None,
        pace=made["pace"] if made else None,
        agreement=agreement["share"] if agreement else None,
        edges=int(agreement["edges"]) if agreement else None,
        ratios=_class_ratios(text, path),
    )


def _class_ratios(text: str, path) -> dict[str, list[str]]:
    lines = text.split("## Class ratios", 1)[-1].splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("| split |")), None)
    if "## Class ratios" not in text or start is None:
        raise RexError(f"{path}: no class-ratio table; not a dataset card")
    ratios = {}
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        split, *shares = [c.strip() for c in line.strip().strip("|").split("|")]
        key = "paper" if split.startswith("paper") else split
        ratios[key] = [s.removesuffix(" %") for s in shares]
    return ratios


def dataset_label(config: DataConfig) -> str:
    """``TSPTW-50``; the reference code's label rule and a test-only set are named."""
    label = f"{config.problem.upper()}-{config.customers}"
    if config.cvrp_kept != "unserved" or config.pctsptw_compared != "tsptw":
        label += ", reference rule"
    if not config.splits.train and config.splits.test:
        label += f" test ({config.splits.test:,} routes)"
    return label


def dataset_row(name: str, config: DataConfig, cards: str | Path) -> str:
    """The table row of dataset ``name``, from its card under ``cards`` (or not made yet)."""
    card = Path(cards) / name / CARD
    label = dataset_label(config)
    if not card.is_file():
        return f"| {label} | not made yet | | | |"
    figures = card_figures(card)
    made = (
        f"{figures.wall_time}, {figures.pace} instances/s" if figures.wall_time else "not recorded"
    )
    labels = (
        f"{figures.agreement} % of {figures.edges:,} edges" if figures.agreement else "no audit"
    )
    # an empty split prints "—" for every class: the first split with figures, train first
    filled = [k for k, v in figures.ratios.items() if k != "paper" and set(v) != {"—"}]
    split = "train" if "train" in filled else next(iter(filled), None)
    ratio = " : ".join(figures.ratios[split]) if split else "—"
    if split and split != "train":
        ratio = f"{split}: {ratio}"
    elif split and "paper" in figures.ratios:
        ratio += f" ({' : '.join(figures.ratios['paper'])})"
    return f"| {label} | made ([card]({card.as_posix()})) | {made} | {labels} | {ratio} |"


def datasets_body(datasets: list[tuple[str, DataConfig]], cards: str | Path) -> str:
    """The markdown table of ``(name, config)`` datasets (what stands between the markers)."""
    lines = [
        "| dataset | state | made in | labels vs the exact audit | train classes (paper) |",
        "|---|---|---|---|---|",
        *(dataset_row(name, config, cards) for name, config in datasets),
    ]
    return "\n".join(lines) + "\n"


def datasets_readme(
    text: str, datasets: list[tuple[str, DataConfig]], cards: str | Path, name: str = "README"
) -> str:
    """``text`` (a README, called ``name`` in errors) with :func:`datasets_body` between its
    markers.

    Raises
    ------
    RexError
        When the README lacks either marker.
    """
    return replace_block(text, START, END, datasets_body(datasets, cards), name)
