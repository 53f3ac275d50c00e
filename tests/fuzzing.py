"""Hypothesis settings of the fuzz tests: the same draws every run, new ones on request.

A suite run passes or fails by the code, not by the draw: the fuzz tests draw the same
examples every run (``derandomize``). ``REX_FUZZ_EXPLORE=N`` draws N new examples per
property instead, which is how the fuzzer finds new bugs; each one found becomes a named
test case beside its reader's tests.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

EXPLORE = int(os.environ.get("REX_FUZZ_EXPLORE", "0") or 0)


def fuzz_settings(max_examples: int) -> settings:
    """``max_examples`` fixed draws per property, or ``REX_FUZZ_EXPLORE`` new ones."""
    return settings(
        max_examples=EXPLORE or max_examples,
        derandomize=not EXPLORE,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture],
    )
