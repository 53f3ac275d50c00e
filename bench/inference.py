"""Classifier inference benchmark: seconds to label 10K TSPTW routes (N = 20 or 50) on this CPU.

Sweeps the batch size for the paper's EC (H = 128) in fp32 and in bf16
autocast, and prints each time next to two baselines measured in the same run:

- ``plain``: the straightforward forward of the paper's model, one route per
  sample with the graph encoded once per *step* (as the reference did), batch 256,
  timed on the first ``--plain-routes`` routes and scaled to 10K;
- the fastest annotator (LKH, fast path) on a sample of the same routes, scaled
  to 10K routes, timed before the classifier and again after it (beside other jobs
  the two differ; the end-to-end ratio takes their mean): the goal is at least 250x.

Without ``--run`` it also times the ablations' architectures (EC^-enc, EC^-dec) in fp32.
With ONNX Runtime installed (``pip install onnxruntime``; not a dependency of rex) it
also times the same model exported to ONNX, in fp32 and with ONNX Runtime's dynamic
int8 quantisation of the matrix products, with the share of edge labels that agree
with torch fp32: the runtime levers a deployment could take.

Inputs are built both ways, one time walk per route (``examples_from_routes``)
and one vectorised walk for all (``examples_from_many``), checked identical;
the end-to-end figure uses the latter.

With ``--run RUN_DIR --data DIR`` it uses the trained weights and the dataset's
test routes and prints macro-F1 in fp32 and bf16 (lower precision is only worth
it if macro-F1 is unchanged). Without them: random weights on generated
feasible routes (the cost does not depend on the weights).

Usage: ``python bench/inference.py [--routes 10000] [--customers 20] [--batches 128 512 2048]
[--threads 2] [--run RUN_DIR --data DIR] [--annotator-routes 40] [--plain-routes 2000]``
"""

from __future__ import annotations

import argparse
import copy
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# torch's profiler (the Amdahl line) otherwise prints two "USDT: profiler_start/stop" lines
# into the figures; set before torch loads its profiler library
os.environ.setdefault("KINETO_LOG_LEVEL", "99")
import torch
from roofline import matmul_rate  # bench/roofline.py (bench/ is this script's path)
from torch.utils.flop_counter import FlopCounterMode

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

INPUT_REPEATS = 3  # one timing of a sub-second walk beside other jobs was off by up to 2x


def best_of(repeats: int, rows, build):
    """The fastest of ``repeats`` timings of ``build(instances)``, and its result.

    Each repeat gets fresh copies of the instances: they cache their window scale,
    and a later build would otherwise start from the earlier one's cache.
    """
    best, result = float("inf"), None
    for _ in range(repeats):
        instances = copy.deepcopy([i for i, _, _ in rows])
        started = time.perf_counter()
        result = build(instances)
        best = min(best, time.perf_counter() - started)
    return best, result


def annotator_seconds(sample, annotator) -> float:
    """Seconds per 10K routes of ``annotator`` labelling every route of ``sample``."""
    started = time.perf_counter()
    for instance, route, _ in sample:
        annotate(instance, route, annotator)
    return (time.perf_counter() - started) * 10_000 / sum(len(r) for _, r, _ in sample)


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


class OnnxClassifier:
    """The classifier exported to ONNX, run by ONNX Runtime; called like the torch model.

    Parameters
    ----------
    model
        The torch classifier to export.
    example
        A few inputs of the routes it will classify (the export traces them).
    path
        Where the ONNX file is written.
    threads
        ONNX Runtime's intra-op threads.
    int8
        Quantise the matrix products' weights to int8 (activations per call).
    """

    _inputs = ("graphs", "node_mask", "route_graph", "tails", "heads", "states", "step_mask")

    def __init__(
        self, model: EdgeClassifier, example, path: Path, threads: int, *, int8: bool
    ) -> None:
        import onnxruntime

        batch = collate(example)
        fp32 = path.with_suffix(".fp32.onnx")
        # the exporter's deprecation and tracer notices say nothing about this model
        with torch.inference_mode(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(
                _TensorInputs(model),
                tuple(getattr(batch, name) for name in self._inputs),
                str(fp32),
                input_names=list(self._inputs),
                output_names=["logits"],
                dynamo=False,
                dynamic_axes=_DYNAMIC_AXES,
            )
        if int8:
            import logging

            from onnxruntime.quantization import QuantType, quantize_dynamic

            # it logs a pre-processing hint for image models at WARNING on the root logger
            root = logging.getLogger()
            level = root.level
            root.setLevel(logging.ERROR)
            try:
                quantize_dynamic(str(fp32), str(path), weight_type=QuantType.QInt8)
            finally:
                root.setLevel(level)
        else:
            path = fp32
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        self.session = onnxruntime.InferenceSession(
            str(path), options, providers=["CPUExecutionProvider"]
        )
        # the export drops the inputs a causal decoder never reads (the step mask)
        self.used = {i.name for i in self.session.get_inputs()}

    def eval(self) -> OnnxClassifier:
        return self

    def __call__(self, batch) -> torch.Tensor:
        feed = {name: getattr(batch, name).numpy() for name in self._inputs if name in self.used}
        return torch.from_numpy(self.session.run(None, feed)[0])


class _TensorInputs(torch.nn.Module):
    """The classifier with the batch's tensors as separate inputs (what ONNX export needs)."""

    def __init__(self, model: EdgeClassifier) -> None:
        super().__init__()
        self.model = model

    def forward(self, graphs, node_mask, route_graph, tails, heads, states, step_mask):
        from rex.model.inputs import RouteBatch

        return self.model(
            RouteBatch(graphs, node_mask, route_graph, tails, heads, states, step_mask, tails)
        )


_DYNAMIC_AXES = {
    "graphs": {0: "graphs", 1: "nodes"},
    "node_mask": {0: "graphs", 1: "nodes"},
    "route_graph": {0: "routes"},
    "tails": {0: "routes", 1: "steps"},
    "heads": {0: "routes", 1: "steps"},
    "states": {0: "routes", 1: "steps"},
    "step_mask": {0: "routes", 1: "steps"},
    "logits": {0: "routes", 1: "steps"},
}


def onnx_rows(model, examples, args, baselines: Baselines) -> dict:
    """Table rows of ONNX Runtime fp32 and int8 (nothing without onnxruntime): best seconds."""
    import tempfile

    try:
        import onnxruntime  # noqa: F401
    except ImportError:
        print("onnxruntime is not installed: its rows are skipped (pip install onnxruntime)")
        return {}
    reference = classify(model, examples, batch_size=512)
    truth = np.concatenate([r for p in reference for r in p.labels])
    best = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, int8 in (("onnxruntime fp32", False), ("onnxruntime int8", True)):
            runtime = OnnxClassifier(
                model, examples[:2], Path(folder) / "ec.onnx", args.threads, int8=int8
            )
            best[name], guess = sweep(name, runtime, examples, args.batches, baselines)
            print(
                f"{name}: {100 * np.mean(guess == truth):.2f} % of edge labels as torch fp32"
                + ("" if args.run else " (random weights: near-even logits, a loose bound)")
            )
    return best


ABLATIONS = {
    "EC^-enc fp32": {"node_encoder": "mlp"},  # rows EC^-enc_*: an MLP per node
    "EC^-dec fp32": {"decoder": "mlp"},  # rows EC^-dec_*: every edge on its own
}


def ablation_rows(examples, args, baselines: Baselines) -> None:
    """Table rows of the ablations' architectures in fp32 (the other EC rows of Table 1;
    EC_ce, EC_cbce and EC_scbce share the paper's architecture, timed above)."""
    torch.manual_seed(0)
    for name, overrides in ABLATIONS.items():
        model = EdgeClassifier(ClassifierConfig("tsptw", **overrides)).eval()
        sweep(name, model, examples, args.batches, baselines)


def forward_flops(model: EdgeClassifier, examples) -> float:
    """FLOPs of the linear layers' matrix products per route in one fp32 forward.

    torch's counter does not see the CPU's fused attention kernel: the products of
    attention (a few per cent more at these lengths) are left out, so a time derived
    from this figure is a lower bound.
    """
    sample = examples[:512]
    with torch.inference_mode(), FlopCounterMode(display=False) as counter:
        model(collate(sample))
    return counter.get_total_flops() / sum(len(e.tails) for e in sample)


def linear_share(model: EdgeClassifier, examples, repeats: int = 3) -> float:
    """Share of one fp32 forward's CPU time spent in the linear layers' products (``addmm``,
    ``mm``), from torch's profiler over ``repeats`` forwards of up to 512 routes."""
    from torch.profiler import ProfilerActivity, profile

    batch = collate(examples[:512])
    with torch.inference_mode():
        model(batch)  # warm
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(repeats):
                model(batch)
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    products = sum(e.self_cpu_time_total for e in events if e.key in ("aten::addmm", "aten::mm"))
    return products / total if total else 0.0


def roofline(
    model, examples, *, inputs: float, forward: float, lkh: float, goal: float, threads: int
) -> None:
    """Print the forward's matrix work, the fastest time this CPU's fp32 products allow for it,
    and whether the 250x goal (``goal``, seconds per 10K routes, as ``main`` sets it) fits
    under that bound."""
    per_route = forward_flops(model, examples)
    peak = matmul_rate(1024, 1024, 1024)
    ceiling = 10_000 * per_route / (peak * 1e9)
    print(
        f"roofline: {per_route / 1e6:.1f} MFLOP of linear-layer products per route; the large "
        f"fp32 product runs at {peak:.1f} GFLOP/s on {threads} threads, so the forward takes "
        f"at least {ceiling:.2f} s per 10K routes (measured {forward:.2f} s, "
        f"{100 * ceiling / forward:.0f} % of the bound's rate); with the inputs "
        f"({inputs:.2f} s) at least {inputs + ceiling:.2f} s, {lkh / (inputs + ceiling):.0f}x "
        f"the LKH annotator at best in fp32 (goal 250x, {goal:.2f} s: "
        f"{'within' if inputs + ceiling <= goal else 'beyond'} this CPU's fp32 bound)"
    )
    # Amdahl: what the products' speed (int8, another GEMM) can buy at most
    share = linear_share(model, examples)
    rest = forward * (1 - share)
    print(
        f"outside the linear layers' products the forward spends {100 * (1 - share):.0f} % of "
        f"its time (attention, copies, norms; torch profiler): were the products free, the "
        f"forward would take {rest:.2f} s per 10K routes and end to end {inputs + rest:.2f} s, "
        f"{lkh / (inputs + rest):.0f}x the LKH annotator at best (goal 250x, {goal:.2f} s: "
        f"{'within' if inputs + rest <= goal else 'beyond'} reach of faster products alone)"
    )


def timed(fn, repeats: int = 3) -> float:
    """Best of ``repeats`` wall-clock seconds (after one warm-up call)."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


@dataclass(frozen=True)
class Baselines:
    """Seconds per 10K routes of the run's two baselines, and the scale from its routes to 10K."""

    scale: float
    plain: float
    lkh: float


def sweep(
    name: str, classifier, examples, batches, baselines: Baselines, *, repeats: int = 3, dtype=None
):
    """Time ``classify`` at each batch size (``dtype``: its autocast), print one table row each,
    and return the best seconds per 10K routes with the edge labels of the last call."""
    best, last = float("inf"), []
    for batch in batches:

        def run(batch=batch):
            last[:] = classify(classifier, examples, batch_size=batch, dtype=dtype)

        seconds = timed(run, repeats) * baselines.scale
        best = min(best, seconds)
        print(
            f"| {name} | {batch} | {seconds:.2f} | {baselines.plain / seconds:.1f}x "
            f"| {baselines.lkh / seconds:.0f}x |"
        )
    return best, np.concatenate([r for p in last for r in p.labels])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--routes", type=int, default=10_000)
    parser.add_argument("--batches", type=int, nargs="+", default=[128, 512, 2048])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--run", type=Path, help="trained run directory (uses its weights)")
    parser.add_argument("--data", type=Path, help="dataset directory (uses its test routes)")
    parser.add_argument("--annotator-routes", type=int, default=40)
    parser.add_argument("--customers", type=int, default=20, help="N of the generated routes")
    parser.add_argument("--plain-routes", type=int, default=2000)
    parser.add_argument(
        "--precisions", nargs="+", default=["fp32", "bf16"], choices=["fp32", "bf16"]
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    rows = (
        dataset_routes(args.data, args.routes)
        if args.data
        else generated_routes(args.routes, args.customers)
    )
    if args.run:
        from pipeline.training.run_record import read_run

        model = load_classifier(read_run(args.run).classifier)
    else:
        torch.manual_seed(0)
        model = EdgeClassifier(ClassifierConfig("tsptw")).eval()
    route_lists = [r for _, r, _ in rows]
    per_route_seconds, per_route = best_of(
        INPUT_REPEATS,
        rows,
        lambda instances: [
            examples_from_routes(i, r) for i, r in zip(instances, route_lists, strict=True)
        ],
    )
    features, examples = best_of(
        INPUT_REPEATS, rows, lambda instances: examples_from_many(instances, route_lists)
    )
    same = all(
        np.array_equal(a.node_features, b.node_features)
        and all(np.array_equal(x, y) for x, y in zip(a.states, b.states, strict=True))
        for a, b in zip(per_route, examples, strict=True)
    )
    routes = sum(len(e.tails) for e in examples)
    scale = 10_000 / routes
    customers = len(rows[0][0].distances) - 1
    print(f"{routes} TSPTW-{customers} routes, {args.threads} threads, torch {torch.__version__}")
    print(
        f"inputs, one walk per route (examples_from_routes): {per_route_seconds * scale:.2f} s"
        f" / 10K routes\ninputs, one walk for all (examples_from_many): {features * scale:.2f} s"
        f" / 10K routes ({per_route_seconds / features:.1f}x, identical: {same})"
    )

    subset = examples[: args.plain_routes]
    plain = per_step_forward(model, subset) * 10_000 / sum(len(e.tails) for e in subset)
    print(
        f"plain (graph encoded per step, fp32, batch 256, {len(subset)} routes): "
        f"{plain:.2f} s / 10K routes"
    )

    annotator = make_annotator("lkh")
    sample = rows[: args.annotator_routes]
    lkh = annotator_seconds(sample, annotator)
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
    baselines = Baselines(scale, plain, lkh)
    for name, dtype, batches, repeats in sweeps:
        if name in args.precisions:
            best[name], _ = sweep(
                name, model, examples, batches, baselines, repeats=repeats, dtype=dtype
            )
    if emulated and "bf16" in args.precisions:
        print("bf16 is emulated on this CPU (no native bf16): timed at one batch size, once")
    best.update(onnx_rows(model, examples, args, baselines))
    if not args.run:
        ablation_rows(examples, args, baselines)
    if all(label is not None for _, _, label in rows):
        truth = np.concatenate([np.asarray(r) for _, _, labels in rows for r in labels])
        for name, dtype in (("fp32", None), ("bf16", torch.bfloat16)):
            if name not in args.precisions:
                continue
            predicted = classify(model, examples, batch_size=512, dtype=dtype)
            guess = np.concatenate([r for p in predicted for r in p.labels])
            print(
                f"macro-F1 {name}: {100 * macro_f1(truth, guess, model.config.num_classes):.2f} %"
            )
    # the annotator once more, after the classifier's timings: beside other jobs the two
    # measurements differ, and the end-to-end ratio takes their mean
    lkh_after = annotator_seconds(sample, annotator)
    lkh_before, lkh = lkh, (lkh + lkh_after) / 2
    print(
        f"LKH annotator again, after the classifier's timings: {lkh_after:.1f} s / 10K routes "
        f"(before: {lkh_before:.1f} s; the table's ratios use the first, the lines below "
        f"their mean, {lkh:.1f} s)"
    )
    print("\nbest " + ", best ".join(f"{k} {v:.2f} s" for k, v in best.items()) + " per 10K routes")
    # int8 changes labels (agreement printed above): the end-to-end figure leaves it out
    forward = min(v for k, v in best.items() if "int8" not in k)
    end_to_end = features * scale + forward
    goal = lkh / 250  # 250x the LKH annotator measured in this run
    print(
        f"end to end (inputs + best forward but int8): {end_to_end:.2f} s per 10K routes, "
        f"{lkh / end_to_end:.0f}x the LKH annotator (goal 250x, {goal:.2f} s: "
        f"{'met' if end_to_end <= goal else 'missed'}); with one walk per route: "
        f"{per_route_seconds * scale + forward:.2f} s"
    )
    fp32 = min((v for k, v in best.items() if "fp32" in k), default=None)
    if fp32 is not None:
        roofline(
            model,
            examples,
            inputs=features * scale,
            forward=fp32,
            lkh=lkh,
            goal=goal,
            threads=args.threads,
        )


if __name__ == "__main__":
    main()
