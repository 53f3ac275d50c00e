"""Actual and counterfactual routes side by side, edges coloured by intention; PNG or SVG.

Drawn on the instance's coordinates (longitude / latitude for Kyoto): no map
tiles, nothing fetched from the internet.
"""

from __future__ import annotations

from pathlib import Path

from rex.atomic import atomic_file
from rex.explain.explanation import Explanation
from rex.explain.text import Units

COLOURS = {
    "route_length": "#2ca02c",
    "time_window": "#9467bd",
    "prize_penalty": "#ff7f0e",
    "capacity": "#8c564b",
}
ACTUAL_EDGE, CF_EDGE = "#d62728", "#1f77b4"


def _panel(ax, explanation: Explanation, routes, values, title: str, marked: str) -> None:
    coords = explanation.instance.coords
    visited = {v for r in routes for v in r}
    ax.scatter(coords[1:, 0], coords[1:, 1], s=40, c="#444444", zorder=3)
    ax.scatter(coords[0, 0], coords[0, 1], s=140, marker="*", c="black", zorder=4)
    for node in range(1, len(coords)):
        if node not in visited:
            ax.scatter(coords[node, 0], coords[node, 1], s=160, marker="x", c="red", zorder=5)
    q = explanation.question
    for vehicle, _route in enumerate(routes):
        for intention in values.intentions[vehicle]:
            a, b = coords[intention.tail], coords[intention.head]
            explained = vehicle == q.vehicle and intention.step == q.step
            colour = marked if explained else COLOURS.get(intention.intention, "#7f7f7f")
            ax.annotate(
                "",
                xy=b,
                xytext=a,
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": colour,
                    "lw": 3.0 if explained else 1.6,
                    "shrinkA": 6,
                    "shrinkB": 6,
                },
                zorder=2,
            )
    for node, (x, y) in enumerate(coords):  # the ids the text speaks of, with the names
        label = f"{node} {explanation.names[node]}" if explanation.names else str(node)
        ax.annotate(label, (x, y), fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.tick_params(labelsize=7)


def draw_explanation(
    explanation: Explanation, path: str | Path, units: Units | None = None
) -> Path:
    """Write the two-panel picture to ``path`` (format from the suffix: .png or .svg).

    ``units`` shows the routes' travel as the text does (``2 h 12 min`` for a tour); a
    tour's axes are longitude and latitude.
    """
    units = units or Units()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    path = Path(path)
    if path.suffix.lower() not in (".png", ".svg"):
        raise ValueError(f"picture path {str(path)!r}: expected a .png or .svg file")
    if explanation.instance.coords is None:
        raise ValueError("this instance has no coordinates to draw (travel-time matrix only)")
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    e = explanation
    _panel(axes[0], e, e.actual_routes, e.actual,
           f"actual: {units.duration(e.actual.long_term_length)} of travel", ACTUAL_EDGE)  # fmt: skip
    _panel(axes[1], e, e.counterfactual_routes, e.cf,
           f"counterfactual: {units.duration(e.cf.long_term_length)} of travel", CF_EDGE)  # fmt: skip
    tour = units.clock is not None
    for ax in axes:
        ax.set_xlabel("longitude (°)" if tour else "x", fontsize=8)
        ax.set_ylabel("latitude (°)" if tour else "y", fontsize=8)
    used = sorted({i.intention for v in (e.actual, e.cf) for r in v.intentions for i in r})
    handles = [Line2D([0], [0], color=COLOURS.get(n, "#7f7f7f"), lw=2, label=n) for n in used]
    handles += [
        Line2D([0], [0], color=ACTUAL_EDGE, lw=3, label="actual edge"),
        Line2D([0], [0], color=CF_EDGE, lw=3, label="counterfactual edge"),
        Line2D([0], [0], marker="x", color="red", lw=0, label="not visited"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    try:
        with atomic_file(path, "wb") as handle:  # no half-written picture is left behind
            fig.savefig(handle, dpi=110, format=path.suffix.lower().lstrip("."))
    except OSError as exc:
        raise OSError(f"cannot write the picture {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
    return path
