"""How each run fit its training data, read from its record's ``history.json``.

A row that falls short of the paper needs a measured reason: a model still improving
(under-trained), one whose training figures pull away from validation (a generalisation
gap), or one that fits neither (a task or capacity limit). Each of these is read off the
same few figures of the epoch history: training against validation macro-F1 at the epoch
the checkpoint was kept, and what the two losses did after validation loss stopped
falling. Table 1 prints them from the record, so a note quotes the record, not a log.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Fit:
    """A run's training against validation figures (macro-F1 in [0, 1]).

    Attributes
    ----------
    name
        The run's row name in its table.
    epochs
        Epochs in the history.
    kept_epoch
        The first epoch of highest validation macro-F1: the one the best checkpoint holds
        (Lightning's checkpoint moves only on a strict gain).
    train_macro_f1, val_macro_f1
        Both macro-F1 at ``kept_epoch``. The training figure is the running one over that
        epoch's batches, in train mode, while the weights moved: a little below what the
        end-of-epoch weights would score on the training split.
    lowest_val_loss_epoch, lowest_val_loss, last_val_loss
        Where validation loss was lowest, and its value there and at the last epoch.
    train_loss_then, last_train_loss
        Training loss at ``lowest_val_loss_epoch`` and at the last epoch.
    """

    name: str
    epochs: int
    kept_epoch: int
    train_macro_f1: float | None
    val_macro_f1: float
    lowest_val_loss_epoch: int | None = None
    lowest_val_loss: float | None = None
    last_val_loss: float | None = None
    train_loss_then: float | None = None
    last_train_loss: float | None = None

    @property
    def gap_pp(self) -> float | None:
        """Training minus validation macro-F1 at the kept epoch, in percentage points."""
        if self.train_macro_f1 is None:
            return None
        return 100 * (self.train_macro_f1 - self.val_macro_f1)


def fit_of(name: str, history: dict | None) -> Fit | None:
    """The :class:`Fit` of one run's ``history.json`` (None when it has no validated epoch).

    Parameters
    ----------
    name
        The run's row name.
    history
        ``{"max_epochs": ..., "epochs": [{"epoch", "train_loss", "val_loss",
        "train_macro_f1", "val_macro_f1", ...}, ...]}`` as the training writes it.
    """
    rows = _validated(history)
    if not rows:
        return None
    kept = max(rows, key=lambda r: (r["val_macro_f1"], -r["epoch"]))
    with_loss = [r for r in rows if r.get("val_loss") is not None]
    lowest = min(with_loss, key=lambda r: (r["val_loss"], r["epoch"])) if with_loss else None
    last = rows[-1]
    return Fit(
        name=name,
        epochs=len(rows),
        kept_epoch=int(kept["epoch"]),
        train_macro_f1=kept.get("train_macro_f1"),
        val_macro_f1=float(kept["val_macro_f1"]),
        lowest_val_loss_epoch=None if lowest is None else int(lowest["epoch"]),
        lowest_val_loss=None if lowest is None else float(lowest["val_loss"]),
        last_val_loss=last.get("val_loss"),
        train_loss_then=None if lowest is None else lowest.get("train_loss"),
        last_train_loss=last.get("train_loss"),
    )


def fit_points(history: dict | None) -> list[tuple[int, float | None, float]]:
    """``(epoch, training macro-F1 or None, validation macro-F1)`` of every validated epoch."""
    return [
        (int(r["epoch"]), r.get("train_macro_f1"), float(r["val_macro_f1"]))
        for r in _validated(history)
    ]


def _validated(history: dict | None) -> list[dict]:
    """The history's rows with a validation figure, by epoch (a resumed epoch's row may have
    been appended after later ones)."""
    return sorted(
        (r for r in (history or {}).get("epochs", []) if r.get("val_macro_f1") is not None),
        key=lambda r: r["epoch"],
    )


def _figure(value: float | None, digits: int, scale: float = 1.0) -> str:
    return "—" if value is None else f"{scale * value:.{digits}f}"


def fit_markdown(fits: list[Fit], without: list[str]) -> list[str]:
    """Markdown lines of the fit table (empty when no run has a history).

    ``without``: the names of the table's runs whose record keeps no history.
    """
    if not fits:
        return []
    lines = [
        "Training against validation, from each run's history.json (macro-F1 %, at the epoch",
        "of the kept checkpoint; training macro-F1 is the running figure over that epoch, in",
        "train mode). A gap that grows while validation loss rises over its lowest says the",
        "row is limited by generalisation, not by training time:",
        "",
        "| method | epochs | kept epoch | training | validation | gap (pp) "
        "| lowest validation loss (epoch) | validation loss at the end "
        "| training loss then -> at the end |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for fit in fits:
        gap = fit.gap_pp
        lines.append(
            "| "
            + " | ".join(
                [
                    fit.name,
                    str(fit.epochs),
                    str(fit.kept_epoch),
                    _figure(fit.train_macro_f1, 1, 100),
                    _figure(fit.val_macro_f1, 1, 100),
                    "—" if gap is None else f"{gap:+.1f}",
                    "—"
                    if fit.lowest_val_loss is None
                    else f"{fit.lowest_val_loss:.4f} ({fit.lowest_val_loss_epoch})",
                    _figure(fit.last_val_loss, 4),
                    f"{_figure(fit.train_loss_then, 4)} -> {_figure(fit.last_train_loss, 4)}",
                ]
            )
            + " |"
        )
    if without:
        lines += [
            "",
            "No epoch history on record (trained before records kept one): "
            + ", ".join(without)
            + ".",
        ]
    return lines
