"""The dataset card: ``README.md`` in the dataset directory, with the class-ratio plot (paper Fig. 3)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pipeline.dataset.config import SPLIT_NAMES as SPLITS
from pipeline.dataset.config import AuditConfig, DataConfig
from pipeline.dataset.provenance import DATA_VERSION
from pipeline.dataset.samples import label_rules, read_timings
from pipeline.dataset.shard_sums import SUMS, format_sums, shard_sums
from pipeline.dataset.shards import iter_dataset, read_manifest
from pipeline.table1.paper import paper_class_ratio, paper_size, task_difference
from rex.annotate import class_ratio_per_step
from rex.atomic import write_atomic
from rex.problems.compared import CLASS_NAMES
from rex.wall_time import wall_time

#: the files of a dataset's card, beside its shards: what goes on record without them
CARD, SUMMARY, FIGURE = "README.md", "manifest_summary.json", "class_ratio_train.png"
CARD_FILES = (CARD, SUMMARY, FIGURE, SUMS)
#: what the card was written from (config as given, every split file's size and time), beside it
CARD_STAMP = ".card-inputs.json"


@dataclass(frozen=True)
class AuditSummary:
    """How the dataset's labels agree with the audit annotator's on the audited routes.

    Attributes
    ----------
    annotator : str
        The audit annotator (``exact``).
    routes, edges : int
        Audited vehicle routes and edges.
    confusion : numpy.ndarray
        ``confusion[dataset label, audit label]`` edge counts.
    classes : tuple of str
        Class names.
    failed : tuple of (key, reason)
        Samples the audit annotator could not label (skipped, the next one audited).
    """

    annotator: str
    routes: int
    edges: int
    confusion: np.ndarray
    classes: tuple[str, ...]
    failed: tuple[tuple[str, str], ...] = ()

    @property
    def agreement(self) -> float:
        """Share of audited edges whose label equals the audit's (accuracy)."""
        return float(np.trace(self.confusion) / self.edges) if self.edges else 1.0

    def f1_per_class(self) -> np.ndarray:
        """F1 of the dataset's labels against the audit's, per class."""
        c = self.confusion.astype(float)
        tp = np.diag(c)
        denominator = c.sum(axis=0) + c.sum(axis=1)
        return np.divide(2 * tp, denominator, out=np.ones_like(tp), where=denominator > 0)


def audit_summary(config: DataConfig, splits=SPLITS) -> AuditSummary | None:
    """The audit of every shard of ``splits`` added up (None when no shard was audited)."""
    root, total, annotator, routes, failed = Path(config.output), None, None, 0, []
    for split in splits:
        for entry in read_manifest(root / split).values():
            if not entry.audit:
                continue
            confusion = np.asarray(entry.audit["confusion"], dtype=np.int64)
            total = confusion if total is None else total + confusion
            annotator, routes = entry.audit["annotator"], routes + entry.audit["routes"]
            failed += [(f["key"], f["reason"]) for f in entry.audit.get("failed", [])]
    if total is None:
        return None
    return AuditSummary(
        annotator, routes, int(total.sum()), total, CLASS_NAMES[config.problem], tuple(failed)
    )


def class_counts(directory: Path, num_classes: int) -> tuple[np.ndarray, np.ndarray]:
    """Edge labels per class over every vehicle route of a split, and the shares per step."""
    sequences = [labels for sample in iter_dataset(directory) for labels in sample.labels]
    if not sequences:
        return np.zeros(num_classes, dtype=np.int64), np.zeros((0, num_classes))
    flat = np.concatenate([np.asarray(s) for s in sequences])
    counts = np.bincount(flat, minlength=num_classes)
    return counts, class_ratio_per_step(sequences, num_classes)


def plot_ratios(per_step: np.ndarray, names: tuple[str, ...], path: Path) -> None:
    """Stacked class share per step, written as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(7, 3.2))
    steps = np.arange(1, per_step.shape[0] + 1)
    ax.stackplot(steps, per_step.T * 100, labels=names)
    ax.set_xlabel("step")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # steps are whole numbers
    ax.set_ylabel("share of edges (%)")
    ax.set_xlim(1, max(steps[-1], 2))
    ax.set_ylim(0, 100)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass(frozen=True)
class SplitSummary:
    """What a split's manifest says, small enough to commit beside the card.

    Attributes
    ----------
    shards, samples, bytes : int
        Complete shards, their samples and their size on disk.
    config_hashes : tuple of str
        Config hashes of the shards (one unless the split mixes configs).
    seeds : tuple of int
        First and last first-choice seed (``()`` for an empty split).
    rejected : int
        Instances rejected (recorded in ``*.rejected.json``) and replaced.
    audited_routes : int
        Vehicle routes re-labelled by the audit annotator.
    audit_confusion : list of list of int
        ``[dataset label][audit label]`` edge counts (``[]`` when nothing was audited).
    data_versions, commits : tuple
        Of the code that made the shards.
    wall_seconds, timed_shards : float, int
        Wall time the split was being made (:func:`making_time`) and the shards it covers.
    labels : tuple of int
        Edge labels per class over every route of the split (``()`` where not counted):
        a remade copy whose bytes add up the same but whose labels differ shows here.
    """

    shards: int
    samples: int
    bytes: int
    config_hashes: tuple[str, ...]
    seeds: tuple[int, ...]
    rejected: int
    audited_routes: int
    audit_confusion: list[list[int]]
    data_versions: tuple[int, ...] = ()
    commits: tuple[str, ...] = ()
    wall_seconds: float = 0.0  # the split's making time (:func:`making_time`)
    timed_shards: int = 0  # shards whose entries record it
    labels: tuple[int, ...] = ()


def read_rejections(directory: Path) -> list[dict]:
    """The rejected-instance records (``seed``, ``reason``) of one split directory, in shard order."""
    records = []
    for path in sorted(directory.glob("*.rejected.json")):
        records += json.loads(path.read_text())
    return records


def making_time(entries) -> tuple[float, int]:
    """``(wall seconds, shards)``: how long shards were being made, and of how many it is known.

    Each manifest entry that records it says when its shard was written and how long it took;
    the wall time is the length of the union of those intervals, so shards made side by side
    count once and the hours between two runs of the job not at all.
    """
    spans = sorted(e.making_span for e in entries if e.making_span is not None)
    total, end = 0.0, float("-inf")
    for start, stop in spans:
        if stop > end:
            total += stop - max(start, end)
            end = stop
    return total, len(spans)


def split_summary(config: DataConfig, split: str, labels: tuple[int, ...] = ()) -> SplitSummary:
    """Summarise the manifest, audit and rejection records of one split of ``config``'s
    dataset, with its ``labels`` per class where the caller counted them (:func:`class_counts`)."""
    directory = Path(config.output) / split
    entries = list(read_manifest(directory).values())
    audit = audit_summary(config, (split,))
    wall, timed = making_time(entries)
    return SplitSummary(
        shards=len(entries),
        samples=sum(e.samples for e in entries),
        bytes=sum(e.bytes for e in entries),
        config_hashes=tuple(sorted({e.config_hash for e in entries})),
        seeds=(min(e.first_seed for e in entries), max(e.last_seed for e in entries))
        if entries
        else (),
        rejected=len(read_rejections(directory)),
        audited_routes=audit.routes if audit else 0,
        audit_confusion=audit.confusion.tolist() if audit else [],
        data_versions=tuple(sorted({e.version for e in entries})),
        commits=tuple(sorted({e.commit for e in entries if e.commit})),
        wall_seconds=round(wall, 1),
        timed_shards=timed,
        labels=tuple(int(n) for n in labels),
    )


def write_manifest_summary(
    config: DataConfig, summaries: dict[str, SplitSummary] | None = None
) -> Path:
    """Write ``<output>/manifest_summary.json`` (atomically): :func:`split_summary` per split.

    The shards and manifests are never committed; this file is, beside the card, so that a
    dataset's seeds, sizes and audit stay on record after its shards are gone. ``summaries``
    are used when given (the card has them already).
    """
    root = Path(config.output)
    summaries = summaries or {split: split_summary(config, split) for split in SPLITS}
    payload = {split: asdict(summary) for split, summary in summaries.items()}
    return write_atomic(root / SUMMARY, json.dumps(payload, indent=1) + "\n")


def write_card(config: DataConfig) -> Path:
    """Write ``<output>/README.md`` (atomically), ``class_ratio_train.png``, the manifest
    summary and ``SHA256SUMS`` (every shard's sha256, :mod:`pipeline.dataset.shard_sums`)."""
    root = Path(config.output)
    names = CLASS_NAMES[config.problem]
    counted = {split: class_counts(root / split, len(names)) for split in SPLITS}
    summaries = {split: split_summary(config, split, counted[split][0]) for split in SPLITS}
    write_manifest_summary(config, summaries)
    # every shard's sha256, so that a remade dataset can be checked against this one
    write_atomic(root / SUMS, format_sums(shard_sums(root)))
    lines = [
        f"# {config.problem}-{config.customers} dataset",
        "",
        f"Config hash `{config.hash()}`. N counts customers; the depot is extra "
        "(the reference's TSPTW counted the depot inside N).",
        "",
        f"Made by data version {_versions(summaries)} of the sample-making code; commits: "
        + ", ".join(f"`{c}`" for c in _commits(summaries))
        + ".",
        "",
        f"Every shard's sha256 is in `{SUMS}`: a copy made again from this config is checked "
        f"against it, shard by shard, with `rex data verify DIR --against {SUMS}` (or "
        f"`sha256sum -c {SUMS}` in its root).",
        "",
        "```yaml",
        OmegaConf.to_yaml(OmegaConf.structured(_as_given(config))).rstrip(),
        "```",
        "",
        "| split | shards | samples | bytes | rejected instances | solve s/sample | annotate s/sample |",
        "|---|---|---|---|---|---|---|",
    ]
    rejections = []
    for split, summary in summaries.items():
        rejections += [(split, r["seed"], r["reason"]) for r in read_rejections(root / split)]
        timings = read_timings(root / split)
        solve = f"{np.mean([t.solve_seconds for t in timings]):.3f}" if timings else "—"
        annotate = f"{np.mean([t.annotate_seconds for t in timings]):.3f}" if timings else "—"
        lines.append(
            f"| {split} | {summary.shards} | {summary.samples} | {summary.bytes} | "
            f"{summary.rejected} | {solve} | {annotate} |"
        )
    lines += _making_time_lines(config)
    lines += [
        "",
        "## Class ratios",
        "",
        "| split | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    train_per_step = None
    for split in SPLITS:
        counts, per_step = counted[split]
        if summaries[split].samples == 0:  # an empty split has no ratio, not 0 % of each class
            lines.append(f"| {split} | " + " | ".join("—" for _ in names) + " |")
            continue
        overall = counts / max(1, counts.sum())
        lines.append(f"| {split} | " + " | ".join(f"{100 * v:.1f} %" for v in overall) + " |")
        if split == "train":
            train_per_step = per_step
    lines += _paper_ratio_lines(config)
    if train_per_step is not None and train_per_step.size:
        plot_ratios(train_per_step, names, root / FIGURE)
        lines += [
            "",
            "Share of each class per step (train split, the paper's Fig. 3):",
            "",
            f"![class ratio per step]({FIGURE})",
        ]
    lines += _audit_lines(config, names)
    lines += _counterfactual_lines(root / "cf")
    lines += ["", "## Rejected instances", ""]
    lines += [f"- {split} seed {seed}: {reason}" for split, seed, reason in rejections] or ["none"]
    card = write_atomic(root / CARD, "\n".join(lines) + "\n")
    write_atomic(root / CARD_STAMP, json.dumps(_card_inputs(config), indent=0) + "\n")
    return card


def card_is_current(config: DataConfig) -> bool:
    """Whether the dataset's card was written from its files and config as they are now.

    A rerun of a finished experiment skips rewriting such a card: the class ratios read
    every sample (minutes for 158K). A card is stale once any file of a split (a shard, a
    manifest, a rejection or timing record, an audit) is new or changed since, or the
    config as the user gave it differs (an audit goal's note, for one). A change to the
    card's own code is not seen: ``jobs/make_dataset.py`` always rewrites the card.
    """
    root = Path(config.output)
    stamp = root / CARD_STAMP
    if not all((root / name).is_file() for name in (CARD, SUMMARY)) or not stamp.is_file():
        return False
    try:
        return json.loads(stamp.read_text()) == _card_inputs(config)
    except json.JSONDecodeError:  # a stamp cut short: the card is rewritten
        return False


def _card_inputs(config: DataConfig) -> dict:
    """The config as given and, per split, every file's name, size and modification time."""
    files = {}
    for split in SPLITS:
        directory = Path(config.output) / split
        if directory.is_dir():
            for path in sorted(directory.iterdir()):
                if path.is_file() and not path.name.startswith("."):
                    info = path.stat()
                    files[f"{split}/{path.name}"] = [info.st_size, info.st_mtime_ns]
    given = OmegaConf.to_yaml(OmegaConf.structured(_as_given(config)))
    return {"config": given, "files": files}


def publish_card(config: DataConfig, to: str | Path) -> list[Path]:
    """Copy the dataset's card, class-ratio figure and manifest summary into folder ``to``.

    The shards stay where they are (they are never committed); these small files are the
    dataset's record (``results/datasets/<name>/`` in this repository). Each copy is
    atomic, so an interrupted copy leaves the previous card whole. Returns the files
    written: a file the card does not have (no training split: no figure) is left out, and
    so is one already there with the same bytes (a resumed experiment leaves the
    committed card untouched).
    """
    root, to = Path(config.output), Path(to)
    to.mkdir(parents=True, exist_ok=True)
    written = []
    for name in CARD_FILES:
        if not (root / name).is_file():
            continue
        data = (root / name).read_bytes()
        if not (to / name).is_file() or (to / name).read_bytes() != data:
            written.append(write_atomic(to / name, data))
    return written


def _making_time_lines(config: DataConfig) -> list[str]:
    """The dataset's wall time and instances per second, from the shards that record them."""
    entries = [e for split in SPLITS for e in read_manifest(Path(config.output) / split).values()]
    seconds, timed = making_time(entries)
    if not timed or seconds <= 0:
        return []
    samples = sum(e.samples for e in entries if e.making_span is not None)
    covered = "" if timed == len(entries) else f" (recorded for {timed} of {len(entries)} shards)"
    return [
        "",
        f"Made in {wall_time(seconds)} of wall time{covered}: {samples / seconds:.2f} instances "
        "per second. The time is that of the job's runs (the union of the intervals its shards "
        "were being made), not the hours between them.",
    ]


def _paper_ratio_lines(config: DataConfig) -> list[str]:
    """The paper's Table-2 class ratio as the class-ratio table's last row, and how the
    paper's task differs where it does; nothing where the paper has no such dataset."""
    paper = paper_class_ratio(config.problem, config.customers)
    if paper is None:
        return []
    difference = task_difference(
        config.problem, config.customers, config.cvrp_kept, config.pctsptw_compared
    )
    size = paper_size(config.problem, config.customers)
    return [
        "| paper, Table 2 (train) | " + " | ".join(f"{v:.1f} %" for v in paper) + " |",
        "",
        f"The paper's row is its {config.problem.upper()}-{size} training split (128K instances)"
        + (f"; the task differs: {difference}." if difference else "; the same task."),
    ]


def _as_given(config: DataConfig) -> DataConfig:
    """The config with its output as a user would write it: an absolute output (a machine's
    own directory) shown by its last part, ``.../<name>``."""
    output = Path(config.output)
    if not output.is_absolute():
        return config
    try:
        shown = str(output.relative_to(Path.cwd()))
    except ValueError:
        shown = f".../{output.name}"
    return dataclasses.replace(config, output=shown)


def _versions(summaries: dict[str, SplitSummary]) -> str:
    """The data version(s) of the dataset's shards (the current one before any shard exists)."""
    found = sorted({v for s in summaries.values() for v in s.data_versions}) or [DATA_VERSION]
    return " and ".join(map(str, found))


def _commits(summaries: dict[str, SplitSummary]) -> list[str]:
    """The commits that made the dataset's shards (``unrecorded`` for entries made before
    commits were recorded)."""
    found = sorted({c for s in summaries.values() for c in s.commits})
    return found or ["unrecorded"]


def audit_failure(config: DataConfig, audit: AuditSummary | None = None) -> str | None:
    """Why the dataset's labels fail the audit gate (None when they pass or none were audited).

    ``audit``: the dataset's :func:`audit_summary`, when the caller has it already (read
    from the manifests otherwise).
    """
    audit = audit or audit_summary(config)
    if audit is None or audit.agreement >= config.audit.min_agreement:
        return None
    return (
        f"labels agree with the {audit.annotator} audit on {100 * audit.agreement:.2f} % of "
        f"{audit.edges} edges, below audit.min_agreement={100 * config.audit.min_agreement:.2f} %"
    )


def goal_shortfall(config: DataConfig, audit: AuditSummary | None = None) -> str | None:
    """How the labels fall short of ``audit.goal`` while passing the gate below it (else None).

    ``audit``: as for :func:`audit_failure`.
    """
    audit = audit or audit_summary(config)
    goal = config.audit.goal
    if audit is None or goal is None or not config.audit.min_agreement <= audit.agreement < goal:
        return None
    return (
        f"labels agree with the {audit.annotator} audit on {100 * audit.agreement:.2f} % of "
        f"{audit.edges} edges, below audit.goal={100 * goal:.2f} % (the gate, "
        f"audit.min_agreement={100 * config.audit.min_agreement:.2f} %, stands lower on "
        f"purpose: {config.audit.goal_note.strip()})"
    )


def _audit_lines(config: DataConfig, names: tuple[str, ...]) -> list[str]:
    """The card's label-quality section: agreement of the labels with the audit annotator."""
    from rex.annotate import make_annotator

    lines = [
        "",
        "## Label quality",
        "",
        f"Annotator: {make_annotator(config.annotator, **label_rules(config), **config.annotator_options).describe(config.problem)}.",
        "",
    ]
    if config.annotator == config.audit.annotator:
        return [
            *lines,
            f"Labels made by the `{config.annotator}` annotator itself (no audit needed).",
        ]
    rows = []
    for split in SPLITS:
        audit = audit_summary(config, (split,))
        if audit is None:
            continue
        f1 = audit.f1_per_class()
        rows.append(
            f"| {split} | {audit.routes} | {audit.edges} | {100 * audit.agreement:.2f} % | "
            + " | ".join(f"{100 * v:.2f} %" for v in f1)
            + f" | {100 * float(f1.mean()):.2f} % |"
        )
    if not rows:
        return [*lines, "No audit recorded."]
    overall = audit_summary(config)
    verdict = "passes" if overall.agreement >= config.audit.min_agreement else "FAILS"
    return [
        *lines,
        f"Labels by `{config.annotator}`; {100 * config.audit.fraction:g} % of "
        f"{_audited_shards(config.audit.shard_stride)} routes "
        f"(at least {config.audit.min_routes} per split) re-labelled by `{overall.annotator}`. "
        f"Overall agreement {100 * overall.agreement:.2f} % on {overall.edges} edges: "
        f"{verdict} the threshold {100 * config.audit.min_agreement:.2f} %."
        + _goal_sentence(config.audit, overall.agreement),
        "",
        "| split | audited routes | edges | accuracy | "
        + " | ".join(f"F1 {n}" for n in names)
        + " | macro-F1 |",
        "|---|---|---|---|" + "---|" * (len(names) + 1),
        *rows,
        *_audit_failure_lines(overall),
    ]


def _goal_sentence(audit: AuditConfig, agreement: float) -> str:
    """What the card adds when the gate stands below the labels' goal: met or missed, and why."""
    if audit.goal is None or audit.goal <= audit.min_agreement:
        return ""
    if agreement >= audit.goal:
        return f" It meets its goal of {100 * audit.goal:.2f} % too."
    return (
        f" **Below its goal of {100 * audit.goal:.2f} %**, which the gate stands under on "
        f"purpose: {audit.goal_note.strip()}"
    )


def _audited_shards(stride: int) -> str:
    """Which shards the audit reads, in words (an ordinal for the stride: every 4th shard)."""
    if stride == 1:
        return "each shard's"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(
        stride % 10 if stride % 100 not in (11, 12, 13) else 0, "th"
    )
    return f"every {stride}{suffix} shard's"


def _audit_failure_lines(audit: AuditSummary) -> list[str]:
    """The samples the audit annotator could not label, with the first reason."""
    if not audit.failed:
        return []
    key, reason = audit.failed[0]
    return [
        "",
        f"{len(audit.failed)} sample(s) could not be labelled by `{audit.annotator}` and were "
        f"replaced in the audit by the shard's next sample; the first: {key}: {reason}",
    ]


def _counterfactual_lines(directory: Path) -> list[str]:
    """How many counterfactual samples skip customers, and how many each."""
    if not read_manifest(directory):
        return []
    metas = [s.meta for s in iter_dataset(directory)]
    if not metas:
        return []
    skipped = [len(m.get("skipped", [])) for m in metas]
    redraws = [int(m.get("redraws", 0)) for m in metas]
    replaced = len(read_rejections(directory))
    skipping = [k for k in skipped if k]
    mean = np.mean(skipping) if skipping else 0.0
    return [
        "",
        "## Counterfactual samples",
        "",
        f"{len(skipping)} of {len(skipped)} counterfactual routes "
        f"({100 * len(skipping) / len(skipped):.1f} %) are best effort: they skip customers no "
        f"order could still reach after the alternative edge ({mean:.2f} skipped per such "
        f"route, at most {max(skipped)}). Their labels cover the customers they visit.",
        "",
        f"Every sample is a counterfactual of its test instance's route: "
        f"{sum(1 for r in redraws if r)} sample(s) needed another question on the same "
        f"instance ({sum(redraws)} redraws in all), and {replaced} test instance(s) were "
        "replaced by a reserve seed because no question on them could be built.",
    ]
