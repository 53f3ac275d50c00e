"""Which edge loss a training uses, validated without torch (configs load before the model)."""

from __future__ import annotations

from dataclasses import dataclass

from rex.errors import RexError, check_choice

LOSSES = ("ce", "cbce", "scbce")
SCBCE_FORMS = ("paper", "reference")


class LossConfigError(RexError):
    """A loss setting is unknown or out of range."""


@dataclass(frozen=True)
class LossConfig:
    """Which loss, its class-balancing parameter ``beta`` in [0, 1), and label smoothing.

    ``label_smoothing`` (epsilon in [0, 1)): each step's target puts ``1 - epsilon`` on
    its label and ``epsilon`` spread evenly over all classes (0, the paper's: one-hot), a
    regulariser that leaves the model as it is.
    """

    name: str = "scbce"
    beta: float = 0.99
    scbce_form: str = "paper"
    label_smoothing: float = 0.0

    def __post_init__(self) -> None:
        check_choice(self.name, LOSSES, "loss.name", LossConfigError)
        if not 0.0 <= self.beta < 1.0:
            raise LossConfigError(f"loss.beta must lie in [0, 1), got {self.beta}")
        if not 0.0 <= self.label_smoothing < 1.0:
            raise LossConfigError(
                f"loss.label_smoothing must lie in [0, 1), got {self.label_smoothing}"
            )
        check_choice(self.scbce_form, SCBCE_FORMS, "loss.scbce_form", LossConfigError)
