"""Training-step probes toward the goal of 2,000 routes/s: each against the current step, same batches.

Every probe trains copies of the same EC (H = 128, fp32, Adam 1e-3) from the
same initial weights on the same TSPTW-20 routes, steps interleaved (A, B, A,
B, ... with the order flipped every pass) so that a busy machine slows both
sides alike, and prints the median step's routes per second and the ratio to
the baseline it names. Losses are compared too: a probe that changes the
arithmetic says so.

- ``qkv``: q, k, v taken from the fused projection by ``split`` + ``transpose``
  instead of the current ``view`` + ``permute`` + ``unbind`` (whose backward
  stacks three zero-filled gradients and copies a 5-D strided tensor);
- ``deterministic``: ``torch.use_deterministic_algorithms(True)`` as
  ``jobs/train.py``'s Lightning trainer sets it, with and without the
  filling of uninitialised memory, against torch's default;
- ``batch``: batch sizes 128 / 512 / 1024 against 256 (per epoch of the same
  routes);
- ``adam``: torch's multi-tensor (``foreach``) and fused Adam against the
  per-parameter loop that ``torch.optim.Adam`` picks on the CPU;
- ``bf16``: the step under bf16 autocast (what ``trainer.precision=bf16-mixed`` runs)
  against fp32: whether this CPU's bf16 (AMX, AVX-512 BF16 or emulated) pays.

Usage: ``python bench/train_probes.py [--data data/tsptw20/train] [--routes 2048]
[--threads 1] [--probes qkv deterministic batch adam bf16]``
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch

import rex.model.classifier as classifier
from pipeline.training.config import cpu_has_native_bf16
from pipeline.training.data import RouteShards
from rex.errors import RexError
from rex.model import ClassifierConfig, EdgeClassifier, LossConfig, edge_loss
from rex.model.inputs import collate


def split_transpose_heads(qkv, heads):
    """``classifier._split_heads`` by split + transpose instead of view + permute + unbind."""
    b, t, width = qkv.shape
    return tuple(
        z.view(b, t, heads, width // (3 * heads)).transpose(1, 2)
        for z in qkv.split(width // 3, dim=-1)
    )


@dataclass
class Side:
    """One side of a probe: its own model copy, optimiser, batches and a setup run before each step."""

    name: str
    batches: list
    setup: Callable[[], None]
    model: EdgeClassifier
    adam_options: dict[str, bool] = field(default_factory=dict)  # foreach= / fused=
    bf16: bool = False  # forward and loss under bf16 autocast, as Lightning's bf16-mixed
    optimizer: torch.optim.Optimizer = field(init=False)
    seconds: list[float] = field(default_factory=list)  # per pass over its batches
    losses: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=1e-3, **self.adam_options)

    def train_pass(self, loss_config: LossConfig) -> None:
        self.setup()
        started = time.perf_counter()
        for batch in self.batches:
            self.optimizer.zero_grad()
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
                loss = edge_loss(self.model(batch), batch.labels, loss_config)
            loss.backward()
            self.optimizer.step()
            self.losses.append(loss.item())
        self.seconds.append(time.perf_counter() - started)


ORIGINAL_HEADS = classifier._split_heads


def default_mode() -> None:
    """The current step: the library's head split, torch's default algorithms."""
    classifier._split_heads = ORIGINAL_HEADS
    torch.use_deterministic_algorithms(False)
    torch.utils.deterministic.fill_uninitialized_memory = True


def compare_losses(losses: list[float], baseline: list[float]) -> str:
    """Whether a side's step losses equal the baseline's (the same arithmetic) or how far off."""
    if losses == baseline:
        return "same losses"
    if len(losses) != len(baseline):
        return "other steps"
    worst = max(abs(a - b) for a, b in zip(losses, baseline, strict=True))
    return f"losses differ by at most {worst:.2e}"


def run_probe(title: str, sides: list[Side], routes: int, passes: int) -> None:
    """Interleave the sides' passes, then print rates against the first side."""
    loss_config = LossConfig()
    for i in range(passes):
        for side in sides if i % 2 == 0 else sides[::-1]:
            side.train_pass(loss_config)
    default_mode()
    baseline = statistics.median(sides[0].seconds[1:])  # the first pass warms up
    print(f"{title} (baseline: {sides[0].name})")
    for side in sides:
        seconds = statistics.median(side.seconds[1:])
        same = compare_losses(side.losses, sides[0].losses)
        print(
            f"  {side.name:34s} {routes / seconds:6.0f} routes/s  x{baseline / seconds:.2f}  ({same})",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/tsptw20/train")
    parser.add_argument("--routes", type=int, default=2048)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--passes", type=int, default=5)
    parser.add_argument(
        "--probes",
        nargs="+",
        default=["qkv", "deterministic", "batch", "adam"],
        choices=["qkv", "deterministic", "batch", "adam", "bf16"],
    )
    args = parser.parse_args()
    try:
        examples = list(RouteShards(args.data, shuffle=False, limit=args.routes, cache={}))
    except RexError as exc:
        parser.error(str(exc))  # one line, exit 2
    routes = len(examples) // 1024 * 1024
    if routes == 0:
        parser.error(f"--routes {args.routes}: needs at least 1024 routes in {args.data}")
    examples = examples[:routes]
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    base = EdgeClassifier(ClassifierConfig(problem="tsptw")).train()

    def batched(size: int) -> list:
        return [collate(examples[i : i + size]) for i in range(0, routes, size)]

    def heads(fn):
        def setup() -> None:
            default_mode()
            classifier._split_heads = fn

        return setup

    def deterministic(fill: bool):
        def setup() -> None:
            default_mode()
            torch.use_deterministic_algorithms(True)
            torch.utils.deterministic.fill_uninitialized_memory = fill

        return setup

    print(
        f"EC (H = 128) on {args.data}: {routes} routes, fp32, {args.threads} thread(s), "
        f"{args.passes} interleaved passes (median of the last {args.passes - 1}), "
        f"torch {torch.__version__}"
    )
    b256 = batched(256)
    if "qkv" in args.probes:
        run_probe(
            "q, k, v from the fused projection",
            [
                Side(
                    "view + permute + unbind (current)",
                    b256,
                    heads(ORIGINAL_HEADS),
                    copy.deepcopy(base),
                ),
                Side("split + transpose", b256, heads(split_transpose_heads), copy.deepcopy(base)),
            ],
            routes,
            args.passes,
        )
    if "deterministic" in args.probes:
        run_probe(
            "deterministic algorithms (jobs/train.py sets them)",
            [
                Side("torch default", b256, default_mode, copy.deepcopy(base)),
                Side("deterministic", b256, deterministic(True), copy.deepcopy(base)),
                Side(
                    "deterministic, memory not filled",
                    b256,
                    deterministic(False),
                    copy.deepcopy(base),
                ),
            ],
            routes,
            args.passes,
        )
    if "batch" in args.probes:
        run_probe(
            "batch size (per epoch of the same routes; Adam 1e-3 for all)",
            [
                Side(
                    f"batch {size}",
                    b256 if size == 256 else batched(size),
                    default_mode,
                    copy.deepcopy(base),
                )
                for size in (256, 128, 512, 1024)
            ],
            routes,
            args.passes,
        )
    if "adam" in args.probes:
        run_probe(
            "Adam's update (the library trains with the default)",
            [
                Side("per-parameter loop (default)", b256, default_mode, copy.deepcopy(base)),
                Side(
                    "multi-tensor (foreach)",
                    b256,
                    default_mode,
                    copy.deepcopy(base),
                    {"foreach": True},
                ),
                Side("fused", b256, default_mode, copy.deepcopy(base), {"fused": True}),
            ],
            routes,
            args.passes,
        )
    if "bf16" in args.probes:
        run_probe(
            f"bf16 autocast (trainer.precision=bf16-mixed; native bf16 here: "
            f"{cpu_has_native_bf16()})",
            [
                Side("fp32 (32-true)", b256, default_mode, copy.deepcopy(base)),
                Side("bf16 autocast", b256, default_mode, copy.deepcopy(base), bf16=True),
            ],
            routes,
            args.passes,
        )


if __name__ == "__main__":
    main()
