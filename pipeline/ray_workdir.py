"""Where a job's relative paths point when Ray runs it from a copy of its working directory.

``ray job submit --working-dir .`` uploads the directory and runs the job (and every Ray
worker of it) inside an unpacked copy under Ray's session folder
(``.../runtime_resources/working_dir_files/_ray_pkg_<hash>/``). Whatever a job writes
there under a relative path is gone with the cluster's session, and the next submission
(another copy) would not find it to resume from. Jobs that write datasets, runs or tables
check with :func:`ray_working_copy` and ask for a root that outlives the session.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from pathlib import Path

#: the path part Ray unpacks every job's working directory under
_COPIES = os.path.join("runtime_resources", "working_dir_files")


def ray_working_copy(directory: str | os.PathLike | None = None) -> Path | None:
    """The root of Ray's unpacked working-directory copy holding ``directory`` (default: the
    current directory), or None when it lies outside one."""
    parts = Path(directory or os.getcwd()).resolve().parts
    for i in range(len(parts) - 2):
        if os.path.join(parts[i], parts[i + 1]) == _COPIES:
            return Path(*parts[: i + 3])
    return None


def in_directory(root: str | os.PathLike, function: Callable) -> Callable:
    """``function`` run with ``root`` as the current directory: for Ray tasks, whose workers
    start in Ray's copy of the job's directory (or the raylet's), so that the relative paths
    of their arguments mean what they mean to the driver."""
    root = os.fspath(root)

    @functools.wraps(function)
    def run(*args, **kwargs):
        os.chdir(root)
        return function(*args, **kwargs)

    return run
