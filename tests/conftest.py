"""Shared helpers: instances with feasible, completable prefixes."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

# The suite's models are tiny: a second torch intra-op thread only spins against the suite's
# own subprocesses, Ray workers and servers on 2 cores (the training-fault tests took 1.4x as
# long with it). Set before torch is imported; the jobs the tests start inherit it.
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import pytest

from rex.problems import generate
from rex.problems.base import RoutingInstance

PROBLEM_NAMES = ("tsp", "tsptw", "pctsp", "pctsptw", "cvrp")
HEAVY = ("training", "mlflow", "ray", "browser")  # each implies "slow": the fast loop skips it


def pytest_collection_modifyitems(config, items):
    """A test that trains, uses MLflow, starts Ray or drives a browser is slow."""
    for item in items:
        if any(item.get_closest_marker(name) for name in HEAVY):
            item.add_marker(pytest.mark.slow)


def trains(test):
    """Mark a test that trains a run or scores one (MLflow included): slow, out of the fast loop,
    where a module's other tests (wording, refusals, small pure functions) stay in it."""
    return pytest.mark.training(pytest.mark.mlflow(test))


def run_watching_torch(statements: str) -> tuple[int | None, bool, str]:
    """Run ``statements`` (which set ``code``, or raise SystemExit) in a fresh interpreter: the
    exit status, whether torch had been imported by then, and stderr (bad input fails fast)."""
    probe = f"""import sys
try:
{textwrap.indent(statements, "    ")}
except SystemExit as stop:
    code = stop.code
print("exit", code, "torch" in sys.modules)
"""
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=False
    )
    _, code, torch_loaded = done.stdout.split()
    return int(code), torch_loaded == "True", done.stderr


def feasible_route(instance: RoutingInstance, rng: np.random.Generator, seed: int) -> tuple:
    """A feasible flat route of ``instance`` that does not come from a solver.

    TSPTW/PCTSPTW: the generator's random tour (feasible by construction);
    CVRP: a random order cut whenever the next demand does not fit;
    TSP/PCTSP: a random order of all customers.
    """
    if instance.problem in ("tsptw", "pctsptw"):
        _, tour = type(instance).generate(instance.customers, seed, with_tour=True)
        return tour
    order = rng.permutation(np.arange(1, instance.num_nodes)).tolist()
    if instance.problem != "cvrp":
        return (0, *order, 0)
    flat, load = [0], 0
    for node in order:
        if load + instance.demands[node] > instance.capacity:
            flat.append(0)
            load = 0
        flat.append(node)
        load += int(instance.demands[node])
    return (*flat, 0)


def completable_prefix(instance: RoutingInstance, rng: np.random.Generator, seed: int) -> tuple:
    """A random-length prefix of a feasible route (so a feasible completion exists)."""
    route = feasible_route(instance, rng, seed)
    cut = int(rng.integers(1, len(route) - 1))
    return tuple(route[:cut])


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def instances(problem: str, customers: int, seeds) -> list[RoutingInstance]:
    """Generated instances of one problem."""
    return [generate(problem, customers, seed) for seed in seeds]


@pytest.fixture
def ctrl_c_after():
    """``ctrl_c_after(seconds)``: this process gets SIGINT that long from now, as from Ctrl-C.

    Python's own SIGINT handler is put in place for the test (a suite started as a shell's
    background job has SIGINT ignored), and the timer and handlers are restored after it.
    """
    import signal

    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGALRM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGALRM, lambda *_: os.kill(os.getpid(), signal.SIGINT))

    def arm(seconds: float) -> None:
        signal.setitimer(signal.ITIMER_REAL, seconds)

    yield arm
    signal.setitimer(signal.ITIMER_REAL, 0)
    for sig, handler in handlers.items():
        signal.signal(sig, handler)
