"""Clean up after an embedded local Ray whose driver was killed (SIGKILL skips Ray's own exit).

Ray ties its GCS and raylet to the driver, but the dashboard and runtime-env
agents it starts outlive a SIGKILLed driver. :func:`watch` snapshots every
process the driver started (with its start time, so a reused PID is never
touched) and leaves a small process that waits for the driver to end and then
kills whatever of that snapshot is still alive. It does nothing for a cluster
the driver merely joined.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def _start_time(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def descendants(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (Linux ``/proc``)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            parent = int(Path(entry, "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(parent, []).append(int(entry.name))
    found, stack = [], [pid]
    while stack:
        for child in children.get(stack.pop(), []):
            found.append(child)
            stack.append(child)
    return found


def _is_ray(pid: int) -> bool:
    """Whether ``pid`` is one of Ray's processes (its command line names Ray)."""
    try:
        command = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"ray" in command.lower()


def watch(driver: int | None = None) -> subprocess.Popen | None:
    """Start the watchdog for the Ray processes ``driver`` (this process) has started so far.

    Only processes whose command line names Ray are watched: other children of the
    driver are none of its business.
    """
    if not Path("/proc").is_dir():
        return None  # not Linux: nothing to snapshot
    driver = driver or os.getpid()
    targets = [
        f"{pid}:{start}"
        for pid in descendants(driver)
        if _is_ray(pid) and (start := _start_time(pid))
    ]
    if not targets:
        return None
    return subprocess.Popen(
        [sys.executable, "-m", "pipeline.ray_watchdog", str(driver), *targets],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # outlives the driver's process group
    )


def _main(driver: int, targets: list[str]) -> None:
    while _start_time(driver) is not None:
        time.sleep(1.0)
    time.sleep(2.0)  # a normal exit shuts Ray down itself: give it the time
    for target in targets:
        pid, start = target.split(":")
        if _start_time(int(pid)) == start:
            try:
                os.kill(int(pid), signal.SIGKILL)
            except ProcessLookupError:
                pass


if __name__ == "__main__":
    _main(int(sys.argv[1]), sys.argv[2:])
