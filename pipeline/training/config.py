"""Training config: a typed OmegaConf schema for one classifier variant and its run."""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

from pipeline.dataset.config import ConfigError, load_structured
from rex.errors import RexError, check_choice
from rex.model.config import AUGMENTATIONS, Architecture
from rex.model.loss_config import LossConfig

PRECISIONS = ("32-true", "32", "bf16-mixed", "bf16-true", "16-mixed", "64-true")
ACCELERATORS = ("auto", "cpu", "gpu", "cuda", "mps")


SCHEDULES = ("constant", "plateau")
SCHEDULE_KEYS = ("schedule", "plateau_factor", "plateau_patience", "plateau_threshold", "min_lr")


@dataclass
class OptimSection:
    """Adam (paper: lr 1e-3 constant, batch 256), optionally decayed when validation is flat.

    ``weight_decay`` > 0 trains with AdamW's decoupled weight decay of that strength
    instead (0, the paper's: plain Adam). ``schedule: plateau`` multiplies the learning
    rate by ``plateau_factor`` once validation macro-F1 has not gained more than
    ``plateau_threshold`` for ``plateau_patience`` epochs, down to ``min_lr`` (torch's
    ``ReduceLROnPlateau``).
    """

    lr: float = 1e-3
    batch_size: int = 256
    schedule: str = "constant"
    plateau_factor: float = 0.3
    plateau_patience: int = 2
    plateau_threshold: float = 0.001
    min_lr: float = 1e-5
    weight_decay: float = 0.0


@dataclass
class TrainerSection:
    """Lightning Trainer settings."""

    max_epochs: int = 100
    accelerator: str = "auto"
    devices: int = 1
    precision: str = "32-true"
    log_every_n_steps: int = 20
    # torch intra-op threads (None: torch's default); on a busy 2-core machine 1 thread ran
    # faster than 2, as OpenMP threads spin against other processes (bench/train.py)
    threads: int | None = None
    # stop when validation macro-F1 has not improved by more than early_stop_min_delta for
    # this many epochs ("trained to convergence"); None: always run max_epochs
    early_stop_patience: int | None = None
    early_stop_min_delta: float = 0.0
    # >= 2: keep the weights of the k epochs best on validation, and when their average
    # scores higher on validation than the best epoch alone, the average is the run's model
    # (tested and exported); 0: the best epoch, the paper's
    average_top_k: int = 0
    # minutes between checkpoints inside an epoch (checkpoints/last.ckpt, with the place in
    # the epoch's shuffle): a run killed mid-epoch then loses at most these minutes, not the
    # epoch; None: a checkpoint at every epoch end only
    checkpoint_minutes: float | None = None


@dataclass
class DataSection:
    """Which samples to read (``None``: the whole split) and the loader workers."""

    train_limit: int | None = None
    val_limit: int | None = None
    test_limit: int | None = None
    num_workers: int = 0
    cache: bool = True  # keep built examples in memory across epochs (without workers)
    # "dihedral": each training instance seen under a random one of the unit square's eight
    # symmetries (distances, so labels, unchanged; rex.model.augment); "none": as stored
    augment: str = "none"


@dataclass
class TrackingSection:
    """MLflow: tracking URI (default: ``$MLFLOW_TRACKING_URI``, else a local SQLite store)."""

    uri: str | None = None
    experiment: str = "rex"
    registered_model: str | None = None  # default: ec-<problem><customers>
    # the MLflow run this training is a child of (an experiment's parent run)
    parent_run_id: str | None = None


@dataclass
class TrainConfig:
    """One training run of one classifier variant."""

    name: str = "ec_scbce"
    # the model's and the loss's own schemas: their checks run when a config is loaded
    model: Architecture = field(default_factory=Architecture)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimSection = field(default_factory=OptimSection)
    trainer: TrainerSection = field(default_factory=TrainerSection)
    data: DataSection = field(default_factory=DataSection)
    tracking: TrackingSection = field(default_factory=TrackingSection)
    seed: int = 1234
    output: str = "runs/ec_scbce"

    def check(self) -> TrainConfig:
        """Refuse values the schema's types cannot catch, naming them."""
        if self.loss.name == "scbce" and self.model.decoder != "transformer":
            raise ConfigError(
                "loss.name 'scbce' needs the sequential decoder (model.decoder: transformer)"
            )
        if not math.isfinite(self.optim.lr) or self.optim.lr <= 0 or self.optim.batch_size < 1:
            raise ConfigError(
                f"optim.lr ({self.optim.lr}) must be > 0 and optim.batch_size "
                f"({self.optim.batch_size}) >= 1"
            )
        o = self.optim
        check_choice(o.schedule, SCHEDULES, "optim.schedule", ConfigError)
        if not 0 < o.plateau_factor < 1 or o.plateau_patience < 0 or o.plateau_threshold < 0:
            raise ConfigError(
                f"optim.plateau_factor ({o.plateau_factor}) must be in (0, 1), "
                f"optim.plateau_patience ({o.plateau_patience}) and optim.plateau_threshold "
                f"({o.plateau_threshold}) >= 0"
            )
        if not math.isfinite(o.min_lr) or o.min_lr < 0:
            raise ConfigError(f"optim.min_lr must be >= 0, got {o.min_lr}")
        if not math.isfinite(o.weight_decay) or o.weight_decay < 0:
            raise ConfigError(f"optim.weight_decay must be >= 0, got {o.weight_decay}")
        if self.trainer.average_top_k < 0 or self.trainer.average_top_k == 1:
            raise ConfigError(
                "trainer.average_top_k must be 0 (off) or >= 2 checkpoints, got "
                f"{self.trainer.average_top_k}"
            )
        minutes = self.trainer.checkpoint_minutes
        if minutes is not None and (not math.isfinite(minutes) or minutes <= 0):
            raise ConfigError(
                f"trainer.checkpoint_minutes must be > 0 or null (epoch ends only), got {minutes}"
            )
        if minutes is not None and self.data.num_workers:
            # workers interleave their batches: no place in the epoch to resume at
            raise ConfigError(
                f"trainer.checkpoint_minutes={minutes} needs data.num_workers=0, got "
                f"{self.data.num_workers}"
            )
        if self.trainer.max_epochs < 1:
            raise ConfigError(f"trainer.max_epochs must be >= 1, got {self.trainer.max_epochs}")
        check_choice(self.trainer.precision, PRECISIONS, "trainer.precision", ConfigError)
        check_choice(self.trainer.accelerator, ACCELERATORS, "trainer.accelerator", ConfigError)
        if self.trainer.threads is not None and self.trainer.threads < 1:
            raise ConfigError(f"trainer.threads must be >= 1 or null, got {self.trainer.threads}")
        if self.trainer.early_stop_patience is not None and self.trainer.early_stop_patience < 1:
            raise ConfigError(
                "trainer.early_stop_patience must be >= 1 or null (no early stop), got "
                f"{self.trainer.early_stop_patience}"
            )
        delta = self.trainer.early_stop_min_delta
        if not math.isfinite(delta) or delta < 0:
            raise ConfigError(f"trainer.early_stop_min_delta must be >= 0, got {delta}")
        for name in ("train_limit", "val_limit", "test_limit"):
            value = getattr(self.data, name)
            if value is not None and value < 1:
                raise ConfigError(f"data.{name} must be >= 1 or null (all), got {value}")
        check_choice(self.data.augment, AUGMENTATIONS, "data.augment", ConfigError)
        if self.data.num_workers < 0:
            raise ConfigError(f"data.num_workers must be >= 0, got {self.data.num_workers}")
        return self

    def check_hardware(self) -> None:
        """Refuse an accelerator this machine does not have (before any data is read).

        Warns (:class:`SlowPrecisionWarning`) when a bf16 precision would run on a
        CPU without native bf16 arithmetic.
        """
        import torch

        wanted = self.trainer.accelerator
        if wanted in ("gpu", "cuda") and not torch.cuda.is_available():
            raise ConfigError(
                f"trainer.accelerator={wanted!r} but no CUDA GPU is visible here; "
                "use trainer.accelerator=auto (GPU when present, else CPU) or cpu"
            )
        on_cpu = wanted == "cpu" or (wanted == "auto" and not torch.cuda.is_available())
        hint = bf16_hint(self.trainer.precision, on_cpu, cpu_has_native_bf16())
        if hint:
            warnings.warn(hint, SlowPrecisionWarning, stacklevel=2)

    def model_kwargs(self, problem: str) -> dict:
        """Keyword arguments of ``ClassifierConfig`` for ``problem``."""
        return {"problem": problem, **asdict(self.model)}

    def schedule_kwargs(self) -> dict:
        """The learning-rate schedule fields of ``optim``."""
        return {key: getattr(self.optim, key) for key in SCHEDULE_KEYS}

    def loss_kwargs(self) -> dict:
        """Keyword arguments of ``LossConfig``."""
        return asdict(self.loss)


class SlowPrecisionWarning(UserWarning):
    """A precision this machine can run only by emulation, many times slower than fp32."""


def cpu_has_native_bf16() -> bool | None:
    """Whether torch's oneDNN supports bf16 on this CPU (AVX-512 or AMX).

    False on an AVX2-only CPU, where bf16 is emulated; None when this torch
    build cannot say.
    """
    import torch

    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return None


def bf16_hint(precision: str, on_cpu: bool, native_bf16: bool | None) -> str | None:
    """The warning for ``precision`` on a CPU whose bf16 support is ``native_bf16``, or None.

    On a CPU without native bf16 (AVX2 only) torch emulates bf16 matrix products, so
    bf16-mixed training is many times slower than fp32 there, while a CPU with AMX runs
    it faster than fp32 (``bench/train.py``; figures in ``results/bench/``).
    """
    if not on_cpu or not precision.startswith("bf16") or native_bf16 is not False:
        return None
    return (
        f"trainer.precision={precision!r} on a CPU without native bf16 (torch's oneDNN "
        "reports no bf16 support here, e.g. AVX2 only): bf16 is emulated and trained EC "
        "about 10x slower than fp32 on such a CPU; use trainer.precision=32-true"
    )


def load_train_config(path: str | Path | None, overrides: list[str] | None = None) -> TrainConfig:
    """Load a model config YAML (defaults when ``path`` is None) with dot-list overrides."""
    try:
        config: TrainConfig = load_structured(TrainConfig, path, overrides, "training")
    except ConfigError:
        raise
    except RexError as exc:  # the model's or the loss's own check, naming the key
        raise ConfigError(f"bad training config: {exc}") from None
    return config.check()
