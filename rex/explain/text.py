"""The template explanation: deterministic text from an :class:`Explanation`, no network.

Field signs follow :class:`rex.explain.values.Comparison` (``cf - actual``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rex.explain.explanation import Explanation


@dataclass(frozen=True)
class Units:
    """How to show times and lengths: clock times and durations for a tour, plain numbers else."""

    clock: object = None  # callable seconds -> "hh:mm", or None
    remarks: tuple[str, ...] | None = None

    def duration(self, value: float) -> str:
        """A duration (seconds with a clock, instance units otherwise)."""
        if self.clock is None:
            return f"{abs(value):.3f} units"
        seconds = abs(value)
        if seconds < 60:
            return f"{seconds:.0f} s"
        if seconds < 3600:
            return f"{seconds / 60:.0f} min"
        return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"

    def time(self, value: float) -> str:
        """A point in time."""
        return self.clock(value) if self.clock is not None else f"{value:.3f}"


def _more_or_less(delta: float, units: Units, more: str, less: str) -> str:
    if abs(delta) < 1e-9:
        return "the same"
    return f"{units.duration(delta)} {more if delta > 0 else less}"


def _ratio(ratio: dict[str, float]) -> str:
    return ", ".join(f"{100 * v:.0f} % {name}" for name, v in ratio.items()) or "no later edges"


def _window(explanation: Explanation, node: int, units: Units) -> str:
    instance = explanation.instance
    text = explanation.name(node)
    if instance.has_windows:
        low, high = instance.windows[node]
        span = (
            f"{units.time(low)}-{units.time(high)}"
            if units.clock is not None
            else f"from {units.time(low)} to {units.time(high)}"  # a '-' would read as a sign
        )
        text += f" within its window {span}"
    if units.remarks and units.remarks[node]:
        text += f' ("{units.remarks[node]}")'
    return text


# what each intention means, in the words of the person who drives the route
PLAIN_INTENTIONS = {
    "route_length": "keeps the route short",
    "time_window": "is there to meet an opening time",
    "prize_penalty": "collects prizes or avoids penalties",
    "capacity": "follows from the vehicle's capacity",
}


def template_text(explanation: Explanation, units: Units | None = None) -> str:
    """Explain the actual edge against the counterfactual one in plain sentences (Markdown)."""
    e, units = explanation, units or Units()
    c = e.comparison
    tail, head = e.actual.edge
    alternative = e.cf.edge[1]
    actual_intent = e.actual.intentions[e.question.vehicle][e.question.step - 1]
    cf_intent = e.cf.intentions[e.question.vehicle][e.question.step - 1]
    vehicle = f"vehicle {e.question.vehicle + 1}, " if e.instance.multi_vehicle else ""

    def intent(x):
        plain = PLAIN_INTENTIONS.get(x.intention, x.intention.replace("_", " "))
        return plain + (f" (confidence {x.probability:.0%})" if x.probability is not None else "")

    lines = [
        f"**Why {e.name(head)} after {e.name(tail)} ({vehicle}step {e.question.step}), "
        f"and not {e.name(alternative)}?**",
        "",
        f"**In short.** {_summary(e, units)}",
        "",
        *(
            [
                f"- Both edges have the same intention: each {intent(actual_intent)}; the "
                "difference is in what follows them.",
            ]
            if actual_intent.intention == cf_intent.intention
            else [
                f"- Going from {e.name(tail)} to {e.name(head)} {intent(actual_intent)}.",
                f"- Going from {e.name(tail)} to {e.name(alternative)} instead "
                f"{intent(cf_intent)}; the rest of that route is the best one from there.",
            ]
        ),
        "",
    ]
    # short term: right after the edge
    if c.extra_short_term_time_if_cf is not None:
        lines.append(
            f"Short term: the actual route is at {e.name(head)} at "
            f"{units.time(e.actual.short_term_time)}; the counterfactual is at "
            f"{e.name(alternative)} at {units.time(e.cf.short_term_time)}."
        )
    lines.append(
        f"Travel so far: {_more_or_less(c.extra_short_term_length_if_cf, units, 'more', 'less')}"
        " with the counterfactual edge."
    )
    # long term: the whole solution
    lines.append(
        f"Long term: total travel {units.duration(e.actual.long_term_length)} (actual) vs "
        f"{units.duration(e.cf.long_term_length)} (counterfactual): the counterfactual travels "
        f"{_more_or_less(c.extra_length_if_cf, units, 'more', 'less')}."
    )
    if c.extra_objective_if_cf != c.extra_length_if_cf:
        lines.append(
            f"Objective (length plus penalties): "
            f"{_more_or_less(c.extra_objective_if_cf, units, 'higher', 'lower')} with the counterfactual."
        )
    if c.extra_return_time_if_cf is not None:
        lines.append(
            f"Back at {e.name(0)} at {units.time(e.actual.return_time)} (actual) vs "
            f"{units.time(e.cf.return_time)} (counterfactual); waiting "
            f"{units.duration(e.actual.waiting)} vs {units.duration(e.cf.waiting)}."
        )
    if c.extra_prize_if_cf is not None:
        lines.append(
            f"Prize collected {e.actual.prize:.3f} vs {e.cf.prize:.3f}; open penalties "
            f"{e.actual.penalty:.3f} vs {e.cf.penalty:.3f}."
        )
    if c.extra_trips_if_cf is not None:
        lines.append(
            f"Trips {e.actual.trips} vs {e.cf.trips}; loads {list(e.actual.loads)} vs "
            f"{list(e.cf.loads)}."
        )
    # feasibility
    lines.append("")
    if c.newly_missed_if_cf:
        missed = "; ".join(_window(e, v, units) for v in c.newly_missed_if_cf)
        verb = "reach" if e.instance.visits_all else "visit"
        lines.append(f"**The counterfactual route can no longer {verb} {missed}.**")
    if c.newly_reached_if_cf:
        reached = "; ".join(e.name(v) for v in c.newly_reached_if_cf)
        lines.append(f"The counterfactual route also reaches {reached}, which the actual misses.")
    lines += [
        "",
        "#### Details",
        "",
        f"- Counterfactual completed by {e.counterfactual.solver}; intentions from the "
        f"{e.intention_source} (classes {', '.join(e.actual.class_ratio) or 'none'}).",
        f"- Feasibility ratio after this edge: {100 * e.actual.feasibility_ratio:.0f} % (actual) "
        f"vs {100 * e.cf.feasibility_ratio:.0f} % (counterfactual).",
        f"- Intentions of the later edges: actual {_ratio(e.actual.class_ratio)}; "
        f"counterfactual {_ratio(e.cf.class_ratio)}.",
    ]
    lines += [f"- {note}" for note in (e.size_note, e.scale_note) if note]
    return "\n".join(lines) + "\n"


def _summary(e: Explanation, units: Units) -> str:
    c = e.comparison
    head, alternative = e.actual.edge[1], e.cf.edge[1]
    if c.newly_missed_if_cf:
        names = ", ".join(e.name(v) for v in c.newly_missed_if_cf)
        saving = (
            f", though it travels {units.duration(c.extra_length_if_cf)} less"
            if c.extra_length_if_cf < 0
            else ""
        )
        return (
            f"Going to {e.name(alternative)} instead of {e.name(head)} misses {names}{saving}; "
            f"the actual edge keeps every stop."
            if not e.actual.missed_windows and not e.actual.skipped
            else f"Going to {e.name(alternative)} instead of {e.name(head)} misses {names}{saving}."
        )
    what = (
        "travel"
        if c.extra_objective_if_cf == c.extra_length_if_cf
        else "cost (travel plus penalties)"
    )
    if c.extra_objective_if_cf > 1e-9:
        return (
            f"Both choices keep the same stops; the actual edge saves "
            f"{units.duration(c.extra_objective_if_cf)} of {what}."
        )
    if c.extra_objective_if_cf < -1e-9:
        return (
            f"The alternative saves {units.duration(c.extra_objective_if_cf)} of {what}: "
            "the actual route is not the best one here."
        )
    return "Both choices are equally good: the actual edge is one of several optimal ones."


def plain_text(markdown: str) -> str:
    """The template's Markdown as plain text for a terminal: no ``**``, headings as lines."""
    lines = []
    for line in markdown.splitlines():
        line = re.sub(r"\*\*(.+?)\*\*", r"\1", line)
        heading = re.match(r"#+\s+(.*)", line)
        lines.append(heading[1] + ":" if heading else line)
    return "\n".join(lines) + ("\n" if markdown.endswith("\n") else "")
