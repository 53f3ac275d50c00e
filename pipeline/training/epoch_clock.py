"""Training wall time that survives resumes, and the hardware a run trained on."""

from __future__ import annotations

import os
import platform
import time

from lightning.pytorch.callbacks import Callback


class EpochClock(Callback):
    """Wall seconds of every finished training epoch (validation included).

    The times live in the checkpoint (Lightning saves a callback's
    ``state_dict``), so a run resumed after a stop still knows how long all
    its epochs took, without the hours it spent stopped.
    """

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self._started: float | None = None
        self._carried = 0.0  # seconds of the current epoch before a mid-epoch resume

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._started = time.perf_counter() - self._carried
        self._carried = 0.0

    def on_validation_end(self, trainer, pl_module) -> None:
        # the epoch's validation runs after its training batches; count both, once
        if trainer.sanity_checking or self._started is None:
            return
        self.seconds.append(time.perf_counter() - self._started)
        self._started = None

    @property
    def total(self) -> float:
        """Seconds of all finished epochs."""
        return float(sum(self.seconds))

    def state_dict(self) -> dict:
        state: dict = {"seconds": list(self.seconds)}
        if self._started is not None:  # saved inside an epoch: its seconds so far go along
            state["running"] = time.perf_counter() - self._started
        return state

    def load_state_dict(self, state_dict: dict) -> None:
        self.seconds = [float(s) for s in state_dict.get("seconds", [])]
        self._carried = float(state_dict.get("running", 0.0))


def hardware(threads: int | None) -> str:
    """What trained: the GPU, or the CPU model with the torch threads and cores."""
    import torch

    if torch.cuda.is_available():
        return f"GPU {torch.cuda.get_device_name(0)}"
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    used = threads or torch.get_num_threads()
    return f"CPU {model}, {used} torch thread(s) of {os.cpu_count()} cores"
