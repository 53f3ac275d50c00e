"""How far EC's fp32 training on TSPTW-20 is from what this CPU's matrix units allow.

Issue 12 asks for 2,000 routes/s of fp32 training. This benchmark says whether
that is reachable here, all in one run on the same threads:

- the floating-point work of one training step (forward and backward) of the
  paper's EC on real TSPTW-20 routes, counted by ``torch.utils.flop_counter``
  (matrix products and attention, the work that bounds the step; the element-wise
  work is not counted), per route;
- the fp32 matrix-product rate this CPU reaches: a large square product (its
  practical peak) and the shape EC's linear layers have (``(batch * steps) x H``
  by ``H x H``, H = 128);
- the measured training rate (routes per second, warm, inputs built once).

The ceiling ``rate / FLOPs per route`` is what a step could reach if it did
nothing but matrix products at that rate; the measured rate is set beside it
(and the baseline, the large product, measured in the same run).

Usage: ``python bench/train_roofline.py [--data data/tsptw20/train] [--routes 2048]
[--threads 1 2]``
"""

from __future__ import annotations

import argparse
import time

import torch
from roofline import matmul_rate  # bench/roofline.py (bench/ is this script's path)
from torch.utils.flop_counter import FlopCounterMode

from pipeline.training.data import RouteShards
from rex.errors import RexError
from rex.model import ClassifierConfig, EdgeClassifier, LossConfig, edge_loss
from rex.model.inputs import collate

GOAL = 2000  # routes per second, fp32: the training-speed goal


def train_step(model, optimizer, loss_config, batch) -> None:
    """One fp32 optimisation step on a collated batch."""
    optimizer.zero_grad()
    edge_loss(model(batch), batch.labels, loss_config).backward()
    optimizer.step()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/tsptw20/train")
    parser.add_argument("--routes", type=int, default=2048)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    try:
        examples = list(RouteShards(args.data, shuffle=False, limit=args.routes, cache={}))
    except RexError as exc:
        parser.error(str(exc))  # one line, exit 2
    batches = [
        collate(examples[i : i + args.batch_size]) for i in range(0, len(examples), args.batch_size)
    ]
    batches = [b for b in batches if b.num_routes == args.batch_size]
    routes = sum(b.num_routes for b in batches)
    steps = batches[0].labels.shape[1]
    loss_config = LossConfig()
    torch.manual_seed(0)
    model = EdgeClassifier(ClassifierConfig(problem="tsptw")).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    with FlopCounterMode(display=False) as counter:
        train_step(model, optimizer, loss_config, batches[0])
    per_route = counter.get_total_flops() / batches[0].num_routes
    print(
        f"EC (H = 128) on {args.data}: {routes} routes in batches of {args.batch_size} "
        f"({steps} steps at most), fp32, torch {torch.__version__}"
    )
    print(f"matrix work of one training step: {per_route / 1e6:.1f} MFLOP per route")
    for threads in args.threads:
        torch.set_num_threads(threads)
        peak = matmul_rate(1024, 1024, 1024)
        shaped = matmul_rate(args.batch_size * steps, 128, 128)
        for batch in batches[:2]:
            train_step(model, optimizer, loss_config, batch)  # warm-up
        started = time.perf_counter()
        for batch in batches:
            train_step(model, optimizer, loss_config, batch)
        measured = routes / (time.perf_counter() - started)
        print(
            f"threads {threads}: large product {peak:6.1f} GFLOP/s (ceiling "
            f"{peak * 1e9 / per_route:6.0f} routes/s), EC-shaped product {shaped:6.1f} GFLOP/s "
            f"(ceiling {shaped * 1e9 / per_route:6.0f} routes/s); measured {measured:6.0f} "
            f"routes/s = {measured * per_route / 1e9:5.1f} GFLOP/s, "
            f"{100 * measured * per_route / (peak * 1e9):4.1f} % of the large product's rate; "
            f"{GOAL} routes/s needs {GOAL * per_route / 1e9:5.1f} GFLOP/s "
            f"({100 * GOAL * per_route / (peak * 1e9):4.0f} % of it)",
            flush=True,
        )


if __name__ == "__main__":
    main()
