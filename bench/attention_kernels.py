"""Which attention kernel the classifier's forward should use on this CPU, measured.

The classifier computes attention with torch's fused ``scaled_dot_product_attention``
(on CPU its flash kernel), and under bf16 autocast keeps attention in fp32 while the
linear layers run in bf16. Both choices were made for training; this benchmark checks
them for inference, where there is no backward pass. It times the forward on
generated TSPTW routes (random weights, one torch thread, best of five passes, taken round robin so that other jobs slow every choice alike) with:

- the flash kernel against the unfused math kernel (``SDPBackend.MATH``), fp32 and bf16;
- under bf16 autocast, attention in fp32 (shipped) against attention in bf16.

and prints seconds per 10K routes, the ratio to the shipped choice and how far the
outputs move (largest fp32 difference; share of edges whose argmax agrees in bf16).

    python bench/attention_kernels.py [--customers 20 50] [--routes 1024]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from inference import generated_routes  # bench/inference.py (bench/ is this script's path)
from torch.nn.attention import SDPBackend, sdpa_kernel

import rex.model.classifier as classifier_module
from rex.model import ClassifierConfig, EdgeClassifier, collate, examples_from_many

BATCH = 128
PASSES = 5  # round robin: each pass times every choice once, so contention hits all alike


def _bf16_attention(q, k, v, mask, dropout: float, causal: bool) -> torch.Tensor:
    """Attention in the autocast dtype (bf16), without the shipped cast to fp32."""
    return F.scaled_dot_product_attention(
        q, k, v, attn_mask=mask, dropout_p=dropout, is_causal=causal
    )


@dataclass(frozen=True)
class Choice:
    """One way to run the forward: precision, attention kernel, attention dtype."""

    name: str
    bf16: bool
    kernel: SDPBackend | None = None  # None: torch's pick (flash on CPU)
    attention: Callable | None = None  # None: the shipped ``_attention``
    shipped: bool = False  # what the classifier runs at this precision


def one_pass(model, batches, choice: Choice) -> tuple[float, torch.Tensor]:
    """(seconds, logits) of one pass of ``model`` over ``batches`` as ``choice`` says."""
    shipped = classifier_module._attention
    if choice.attention is not None:
        classifier_module._attention = choice.attention
    try:
        with (
            torch.inference_mode(),
            torch.autocast("cpu", dtype=torch.bfloat16, enabled=choice.bf16),
            sdpa_kernel(choice.kernel) if choice.kernel is not None else nullcontext(),
        ):
            started = time.perf_counter()
            logits = [model(batch) for batch in batches]
            return time.perf_counter() - started, torch.cat(logits).float()
    finally:
        classifier_module._attention = shipped


CHOICES = (
    Choice("fp32, flash kernel (shipped)", bf16=False, shipped=True),
    Choice("fp32, math kernel", bf16=False, kernel=SDPBackend.MATH),
    Choice("bf16, flash kernel, attention in fp32 (shipped)", bf16=True, shipped=True),
    Choice("bf16, math kernel, attention in fp32", bf16=True, kernel=SDPBackend.MATH),
    Choice("bf16, flash kernel, attention in bf16", bf16=True, attention=_bf16_attention),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--customers", type=int, nargs="+", default=[20, 50])
    parser.add_argument("--routes", type=int, default=1024)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    print(
        f"torch {torch.__version__}, 1 thread, batch {BATCH}, best of {PASSES} round-robin passes"
    )
    print("| N | choice | s / 10K routes | vs shipped of its precision | outputs |")
    print("|---|---|---|---|---|")
    for customers in args.customers:
        rows = generated_routes(args.routes, customers)
        examples = examples_from_many([r[0] for r in rows], [r[1] for r in rows])
        batches = [collate(examples[i : i + BATCH]) for i in range(0, len(examples), BATCH)]
        torch.manual_seed(0)
        model = EdgeClassifier(ClassifierConfig("tsptw")).eval()
        best = {choice: float("inf") for choice in CHOICES}
        logits = {}
        for choice in CHOICES:
            one_pass(model, batches[:2], choice)  # warm-up
        for _ in range(PASSES):
            for choice in CHOICES:
                seconds, logits[choice] = one_pass(model, batches, choice)
                best[choice] = min(best[choice], seconds)
        for choice in CHOICES:
            shipped = next(c for c in CHOICES if c.shipped and c.bf16 == choice.bf16)
            per_10k = best[choice] * 10_000 / len(examples)
            ratio = best[shipped] / best[choice]
            outputs = "" if choice is shipped else _difference(logits[shipped], logits[choice])
            print(f"| {customers} | {choice.name} | {per_10k:.2f} | {ratio:.2f}x | {outputs} |")
    print("above 1.00x a choice is faster than the shipped one of its precision on this CPU")
    return 0


def _difference(reference: torch.Tensor, logits: torch.Tensor) -> str:
    agree = float((reference.argmax(-1) == logits.argmax(-1)).float().mean())
    largest = float((reference - logits).abs().max())
    return f"argmax agrees on {100 * agree:.2f} % of edges, largest difference {largest:.1e}"


if __name__ == "__main__":
    raise SystemExit(main())
