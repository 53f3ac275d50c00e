"""What this CPU's matrix units allow: the rate of fp32 matrix products, shared by the
benchmarks that set a measured rate beside its ceiling (``train_roofline.py``,
``inference.py``)."""

from __future__ import annotations

import time

import torch


def matmul_rate(m: int, k: int, n: int, seconds: float = 2.0) -> float:
    """fp32 GFLOP/s of repeated ``(m x k) @ (k x n)`` products for about ``seconds``,
    on torch's current thread count."""
    a, b = torch.randn(m, k), torch.randn(k, n)
    for _ in range(3):
        a @ b  # warm-up: thread pool and caches
    done, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        a @ b
        done += 1
    return 2 * m * k * n * done / (time.perf_counter() - started) / 1e9
