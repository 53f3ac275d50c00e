"""One progress line on stderr, at most every few seconds, for work that reads a whole dataset.

Verifying or summarising a paper-size dataset takes minutes; without a line the command
looks hung. A run shorter than the interval prints nothing, so small datasets stay quiet.
"""

from __future__ import annotations

import sys
import time

from rex.wall_time import wall_time


class ProgressLine:
    """Call as ``progress(done, total)``; prints ``"<what> <done> of <total> <unit>, <left>
    left"`` when ``every`` seconds have passed since the last line, and nothing at the end.

    Parameters
    ----------
    what : str
        The start of the line: the command and the split (``"rex data verify: train"``).
    unit : str
        What is counted (``"shards"``, ``"samples"``).
    every : float
        Seconds between lines (and before the first).
    """

    def __init__(self, what: str, unit: str, every: float = 5.0) -> None:
        self.what, self.unit, self.every = what, unit, every
        self.started = self.last = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if now - self.last < self.every or done >= total:
            return
        self.last = now
        left = (now - self.started) / done * (total - done)
        print(
            f"{self.what} {done:,} of {total:,} {self.unit}, {wall_time(left)} left",
            file=sys.stderr,
            flush=True,
        )
