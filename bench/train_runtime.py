"""Process-level settings of a training run (allocator, OpenMP binding), against the default.

A setting that acts on the whole process (``LD_PRELOAD`` of another malloc,
``OMP_PROC_BIND``) cannot be interleaved with the default inside one process
as ``bench/train_probes.py`` does, so each round starts one child process per
setting, in an order rotated every round, and every child trains its own copy
of the same EC (H = 128, fp32, Adam 1e-3, batch 256, seed 0) on the same
TSPTW-20 routes for a few passes; a child reports the median pass's routes per
second. The parent prints each setting's median over the rounds and its ratio
to ``default`` measured in the same run. Settings whose library is not
installed are listed as skipped.

Usage: ``python bench/train_runtime.py [--data data/tsptw20/train] [--routes 2048]
[--threads 2] [--rounds 3] [--passes 4] [--settings NAME ...]``
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_LIBS = (Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/lib64"), Path("/usr/lib"))


@dataclass
class Setting:
    """One process configuration: extra environment, and the shared library it needs (if any)."""

    name: str
    env: dict[str, str] = field(default_factory=dict)
    needs: str | None = None  # file name of a preloaded library
    rates: list[float] = field(default_factory=list)

    def library(self) -> Path | None:
        """Where the preloaded library is, or ``None`` when it is not installed."""
        return next((d / self.needs for d in _LIBS if (d / self.needs).exists()), None)

    def environment(self) -> dict[str, str]:
        """The child's environment: this process's plus the setting's."""
        env = dict(os.environ, **self.env)
        if self.needs:
            env["LD_PRELOAD"] = str(self.library())
        return env


# OpenMP threads pinned one per core, so a thread does not migrate away from its cache
_BIND = {"OMP_PROC_BIND": "close", "OMP_PLACES": "cores"}
_JEMALLOC_TUNED = "oversize_threshold:1,background_thread:true,dirty_decay_ms:-1,muzzy_decay_ms:-1"
SETTINGS = [
    Setting("default"),
    Setting("jemalloc", needs="libjemalloc.so.2"),
    Setting(
        "jemalloc, no decay",  # the tuning Intel's PyTorch guide gives for training
        {"MALLOC_CONF": _JEMALLOC_TUNED},
        needs="libjemalloc.so.2",
    ),
    Setting("tcmalloc", needs="libtcmalloc_minimal.so.4"),
    Setting("OMP_PROC_BIND=close, OMP_PLACES=cores", _BIND),
    Setting("tcmalloc + OMP binding", _BIND, needs="libtcmalloc_minimal.so.4"),
]


def child(data: str, routes: int, threads: int, passes: int) -> float:
    """Train ``passes`` passes in this process; the median pass's routes per second."""
    spec = importlib.util.spec_from_file_location("train_probes", _HERE / "train_probes.py")
    probes = importlib.util.module_from_spec(spec)
    sys.modules["train_probes"] = probes  # its dataclasses look their module up
    spec.loader.exec_module(probes)
    import torch

    from pipeline.training.data import RouteShards
    from rex.model import ClassifierConfig, EdgeClassifier, LossConfig
    from rex.model.inputs import collate

    examples = list(RouteShards(data, shuffle=False, limit=routes, cache={}))
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = EdgeClassifier(ClassifierConfig(problem="tsptw")).train()
    batches = [collate(examples[i : i + 256]) for i in range(0, len(examples), 256)]
    side = probes.Side("child", batches, probes.default_mode, model)
    for _ in range(passes + 1):  # the first pass warms up
        side.train_pass(LossConfig())
    return len(examples) / statistics.median(side.seconds[1:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/tsptw20/train")
    parser.add_argument("--routes", type=int, default=2048)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--passes", type=int, default=4)
    parser.add_argument(
        "--settings",
        nargs="+",
        metavar="NAME",
        help="only these settings (by name; default is always run first)",
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(
            json.dumps(
                {"routes_per_second": child(args.data, args.routes, args.threads, args.passes)}
            )
        )
        return
    from pipeline.training.data import first_sample
    from rex.errors import RexError

    try:
        first_sample(args.data)  # here, so that bad data is one line and not a child's traceback
    except RexError as exc:
        parser.error(str(exc))  # it names the directory
    if args.routes < 256:
        parser.error(f"--routes {args.routes}: expected at least 256 (one batch)")
    chosen = SETTINGS
    if args.settings:
        names = [s.name for s in SETTINGS]
        unknown = [n for n in args.settings if n not in names]
        if unknown:
            parser.error(f"--settings {unknown[0]!r}: expected one of {names}")
        chosen = [s for s in SETTINGS if s.name == "default" or s.name in args.settings]
    usable = [s for s in chosen if s.needs is None or s.library() is not None]
    for s in chosen:
        if s not in usable:
            print(f"skipped {s.name}: {s.needs} is not installed")
    print(
        f"EC (H = 128) on {args.data}: {args.routes} routes, fp32, {args.threads} thread(s), "
        f"{args.rounds} rounds of one process per setting (order rotated), "
        f"median of {args.passes} passes each"
    )
    command = [sys.executable, __file__, "--child", "--data", args.data]
    command += ["--routes", str(args.routes), "--threads", str(args.threads)]
    command += ["--passes", str(args.passes)]
    for r in range(args.rounds):
        order = usable[r % len(usable) :] + usable[: r % len(usable)]
        for s in order:
            out = subprocess.run(command, env=s.environment(), capture_output=True, text=True)
            if out.returncode != 0:
                sys.exit(f"{s.name}: the child failed (exit {out.returncode}): {out.stderr[-400:]}")
            s.rates.append(json.loads(out.stdout.splitlines()[-1])["routes_per_second"])
    baseline = statistics.median(usable[0].rates)
    for s in usable:
        rate = statistics.median(s.rates)
        spread = ", ".join(f"{x:.0f}" for x in s.rates)
        print(f"  {s.name:40s} {rate:6.0f} routes/s  x{rate / baseline:.2f}  (rounds: {spread})")


if __name__ == "__main__":
    main()
