"""Classifier inference benchmark: seconds to label 10K TSPTW-20 routes on this CPU.

Sweeps the batch size for the paper's EC (H = 128) in fp32 and in bf16
autocast, and prints each time next to two baselines measured in the same run:

- ``plain``: the straightforward forward of the paper's model, one route per
  sample with the graph encoded once per *step* (as the reference did), batch 256;
- the fastest annotator (LKH, fast path) on a sample of the same routes, scaled
  to 10K routes: the "at least 100x faster" goal.

Inputs are built both ways, one time walk per route (``examples_from_routes``)
and one vectorised walk for all (``examples_from_many``), checked identical;
the end-to-end figure uses the latter.

With ``--run RUN_DIR --data DIR`` it uses the trained weights and the dataset's
test routes and prints macro-F1 in fp32 and bf16 (lower precision is only worth
it if macro-F1 is unchanged). Without them: random weights on generated
feasible routes (the cost does not depend on the weights).

Usage: ``python bench/inference.py [--routes 10000] [--batches 128 512 2048]
[--threads 2] [--run RUN_DIR --data DIR] [--annotator-routes 40]``
"""

from __future__ import annotations

import argparse
import copy
import time
from functools import partial
from pathlib import Path

import numpy as np
import torch

from pipeline.training.config import cpu_has_native_bf16
from rex.annotate import annotate, make_annotator
from rex.metrics import macro_f1
from rex.model import (
    ClassifierConfig,
    EdgeClassifier,
    classify,
    collate,
    examples_from_many,
    examples_from_routes,
    load_classifier,
)
from rex.problems.tsptw import TSPTWInstance


def generated_routes(count: int, customers: int = 20):
    """(instance, routes, labels=None) with the generator's feasible tours (no solver needed)."""
    out = []
    for seed in range(count):
        instance, tour = TSPTWInstance.generate(customers, seed, with_tour=True)
        out.append((instance, (tuple(tour),), None))
    return out


def dataset_routes(data_dir: Path, count: int):
    """(instance, routes, labels) of the first ``count`` test samples."""
    from pipeline.dataset.shards import iter_dataset

    out = []
    for sample in iter_dataset(data_dir / "test", checked=True):
        out.append((sample.instance, sample.routes, sample.labels))
        if len(out) >= count:
            break
    return out


def per_step_forward(model: EdgeClassifier, examples, batch_size: int = 256) -> float:
    """The reference's way: every step is a sample holding its own copy of the graph."""
    started = time.perf_counter()
    with torch.inference_mode():
        for start in range(0, len(examples), batch_size):
            chunk = examples[start : start + batch_size]
            batch = collate(chunk)
            steps = batch.tails.shape[1]
            # re-encode the graph for each step, then decode the whole sequence once
            graphs = batch.graphs.repeat_interleave(steps, dim=0)
            mask = batch.node_mask.repeat_interleave(steps, dim=0)
            model.encode_nodes(graphs, mask)
            model(batch)
    return time.perf_counter() - started


def timed(fn, repeats: int = 3) -> float:
    """Best of ``repeats`` wall-clock seconds (after one warm-up call)."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--routes", type=int, default=10_000)
    parser.add_argument("--batches", type=int, nargs="+", default=[128, 512, 2048])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--run", type=Path, help="trained run directory (uses its weights)")
    parser.add_argument("--data", type=Path, help="dataset directory (uses its test routes)")
    parser.add_argument("--annotator-routes", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    rows = dataset_routes(args.data, args.routes) if args.data else generated_routes(args.routes)
    if args.run:
        from pipeline.training.train import read_run

        model = load_classifier(read_run(args.run).classifier)
    else:
        torch.manual_seed(0)
        model = EdgeClassifier(ClassifierConfig("tsptw")).eval()
    # each builder on fresh copies: instances cache their window scale, and both would share it
    fresh = [copy.deepcopy([i for i, _, _ in rows]) for _ in range(2)]
    started = time.perf_counter()
    per_route = [examples_from_routes(i, r) for i, (_, r, _) in zip(fresh[0], rows, strict=True)]
    per_route_seconds = time.perf_counter() - started
    started = time.perf_counter()
    examples = examples_from_many(fresh[1], [r for _, r, _ in rows])
    features = time.perf_counter() - started
    same = all(
        np.array_equal(a.node_features, b.node_features)
        and all(np.array_equal(x, y) for x, y in zip(a.states, b.states, strict=True))
        for a, b in zip(per_route, examples, strict=True)
    )
    routes = sum(len(e.tails) for e in examples)
    scale = 10_000 / routes
    print(f"{routes} TSPTW routes, {args.threads} threads, torch {torch.__version__}")
    print(
        f"inputs, one walk per route (examples_from_routes): {per_route_seconds * scale:.2f} s"
        f" / 10K routes\ninputs, one walk for all (examples_from_many): {features * scale:.2f} s"
        f" / 10K routes ({per_route_seconds / features:.1f}x, identical: {same})"
    )

    plain = per_step_forward(model, examples) * scale
    print(f"plain (graph encoded per step, fp32, batch 256): {plain:.2f} s / 10K routes")

    annotator = make_annotator("lkh")
    sample = rows[: args.annotator_routes]
    started = time.perf_counter()
    for instance, route, _ in sample:
        annotate(instance, route, annotator)
    lkh = (time.perf_counter() - started) * 10_000 / sum(len(r) for _, r, _ in sample)
    print(f"LKH annotator (fast path, {len(sample)} routes): {lkh:.1f} s / 10K routes")

    print("\n| precision | batch | s / 10K routes | vs plain | vs LKH annotator |")
    print("|---|---|---|---|---|")
    best = {}
    # emulated bf16 is ~10x slower than fp32 (no AVX-512 / AMX): one batch size, one pass
    emulated = cpu_has_native_bf16() is False
    sweeps = (
        ("fp32", None, args.batches, 3),
        (
            "bf16",
            torch.bfloat16,
            # the middle batch size (the only one when one is given)
            args.batches[len(args.batches) // 2 :][:1] if emulated else args.batches,
            1 if emulated else 3,
        ),
    )
    for name, dtype, batches, repeats in sweeps:
        for batch in batches:
            run = partial(classify, model, examples, batch_size=batch, dtype=dtype)
            seconds = timed(run, repeats) * scale
            best[name] = min(best.get(name, float("inf")), seconds)
            print(
                f"| {name} | {batch} | {seconds:.2f} | {plain / seconds:.1f}x | {lkh / seconds:.0f}x |"
            )
    if emulated:
        print("bf16 is emulated on this CPU (no native bf16): timed at one batch size, once")
    if all(label is not None for _, _, label in rows):
        truth = np.concatenate([np.asarray(r) for _, _, labels in rows for r in labels])
        for name, dtype in (("fp32", None), ("bf16", torch.bfloat16)):
            predicted = classify(model, examples, batch_size=512, dtype=dtype)
            guess = np.concatenate([r for p in predicted for r in p.labels])
            print(
                f"macro-F1 {name}: {100 * macro_f1(truth, guess, model.config.num_classes):.2f} %"
            )
    print("\nbest " + ", best ".join(f"{k} {v:.2f} s" for k, v in best.items()) + " per 10K routes")
    end_to_end = features * scale + min(best.values())
    print(
        f"end to end (inputs + best forward): {end_to_end:.2f} s per 10K routes "
        f"(goal 1.5 s: {'met' if end_to_end <= 1.5 else 'missed'}); with one walk per route: "
        f"{per_route_seconds * scale + min(best.values()):.2f} s"
    )


if __name__ == "__main__":
    main()
