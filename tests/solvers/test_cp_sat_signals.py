"""CP-SAT solves leave Ctrl-C to Python: a later SIGINT is a KeyboardInterrupt, not a hard kill."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from tests.pipeline.conftest import default_sigint

# Each script solves with a solver whose path goes through CP-SAT, then sends itself SIGINT.
SOLVES = {
    "exact_tsptw": """
        from rex.problems import TSPTWInstance
        from rex.solvers import ExactTSPTWSolver
        instance = TSPTWInstance.generate(8, 0)
        ExactTSPTWSolver().solve(instance, (0,))
    """,
    "exact_tsp_cp_sat": """
        from rex.problems import TSPInstance
        from rex.solvers import ExactSolver
        instance = TSPInstance.generate(8, 0)
        ExactSolver(brute_force_max=0, dp_max=0).solve(instance, (0,))  # force CP-SAT
    """,
}
AFTER = """
    import os, signal, time
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(2)
        print("no interrupt")
    except KeyboardInterrupt:
        print("KeyboardInterrupt")
"""


@pytest.mark.parametrize("solve", sorted(SOLVES))
def test_sigint_after_a_cp_sat_solve_reaches_python(solve):
    """CP-SAT's own SIGINT catching (on by default) is off, so Python's handler survives."""
    script = textwrap.dedent(SOLVES[solve]) + textwrap.dedent(AFTER)
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=default_sigint,
    )
    assert done.returncode == 0, (
        f"killed by the signal (rc {done.returncode}): {done.stderr[-500:]}"
    )
    assert done.stdout.strip() == "KeyboardInterrupt"
