"""Training throughput of EC on TSPTW-20: the previous loop against the current one, same batches.

Both loops train the paper's EC (H = 128, Adam 1e-3, batch 256, step-wise
class-balanced loss) from the same initial weights on the same routes:

- **previous**: every epoch reads the shards and builds the inputs again;
  attention through ``nn.TransformerEncoder`` with an explicit causal mask;
- **current**: inputs built once and kept in memory (``data.cache``);
  fused attention with ``is_causal`` (``rex.model.classifier._encoder_layer``).

Printed: routes per second per epoch (reading and input building included),
for 1 and 2 torch threads, fp32 and bf16 autocast, and the ratio current /
previous measured in the same run. Run it on an idle machine: other busy
processes slow multi-threaded torch down a lot (docs/solvers.md).

Usage: ``python bench/train.py [--data data/tsptw20/train] [--routes 4096] [--epochs 2]``
"""

from __future__ import annotations

import argparse
import time

import torch
from torch import nn

from pipeline.training.data import RouteShards
from rex.model import ClassifierConfig, EdgeClassifier, LossConfig, edge_loss
from rex.model.inputs import collate


def previous_forward(model: EdgeClassifier, batch) -> torch.Tensor:
    """The forward pass as it was: torch's transformer modules, a causal mask tensor."""
    depot = model.depot_projection(batch.graphs[:, :1, :2])
    nodes = model.node_encoder(torch.cat([depot, model.node_projection(batch.graphs[:, 1:])], 1))
    g, n, h = nodes.shape
    flat, offset = nodes.reshape(g * n, h), (batch.route_graph * n)[:, None]
    state = model.state_projection(batch.states)
    edges = model.edge_projection(
        torch.cat([flat[batch.tails + offset], flat[batch.heads + offset], state], -1)
    )
    mask = nn.Transformer.generate_square_subsequent_mask(edges.shape[1], dtype=edges.dtype)
    return model.head(model.decoder(edges, mask=mask, is_causal=True))


def epoch(model, optimizer, loss_config, data, batch_size, forward, bf16) -> float:
    """Routes per second of one training epoch over ``data`` (a RouteShards)."""
    started, routes, pending = time.perf_counter(), 0, []

    def step(examples):
        batch = collate(examples)
        optimizer.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            logits = forward(model, batch)
        edge_loss(logits.float(), batch.labels, loss_config).backward()
        optimizer.step()
        return batch.num_routes

    for example in data:
        pending.append(example)
        if len(pending) == batch_size:
            routes += step(pending)
            pending = []
    if pending:
        routes += step(pending)
    return routes / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/tsptw20/train")
    parser.add_argument("--routes", type=int, default=4096)
    parser.add_argument("--epochs", type=int, default=2)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    loss_config = LossConfig()
    print(f"EC on {args.data}: {args.routes} routes, batch {args.batch_size}, {args.epochs} epochs")
    for threads in args.threads:
        torch.set_num_threads(threads)
        rates = {}
        for name, bf16 in (("previous", False), ("current", False), ("current bf16", True)):
            torch.manual_seed(0)
            model = EdgeClassifier(ClassifierConfig(problem="tsptw")).train()
            optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
            cache = None if name == "previous" else {}
            forward = previous_forward if name == "previous" else EdgeClassifier.forward
            per_epoch = []
            for e in range(args.epochs):
                data = RouteShards(args.data, shuffle=True, seed=1, limit=args.routes, cache=cache)
                data.set_epoch(e)
                per_epoch.append(
                    epoch(model, optimizer, loss_config, data, args.batch_size, forward, bf16)
                )
            rates[name] = per_epoch
            print(
                f"threads {threads} {name:13}: "
                + ", ".join(f"epoch {i + 1} {r:7.0f} routes/s" for i, r in enumerate(per_epoch)),
                flush=True,
            )
        last = {k: v[-1] for k, v in rates.items()}
        print(
            f"threads {threads}: current / previous {last['current'] / last['previous']:.2f}x "
            f"(fp32, epoch {args.epochs}); bf16 / fp32 {last['current bf16'] / last['current']:.2f}x"
        )


if __name__ == "__main__":
    main()
