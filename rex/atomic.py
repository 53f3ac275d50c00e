"""Writes that leave either the old file or the whole new one, never a part.

Every file rex writes for a user (instances, pictures, weights, tables, records) goes
through :func:`atomic_file`: the content is written beside the target under a hidden
temporary name and renamed over it in one step, so a crash, a full disk or Ctrl-C in the
middle leaves the target as it was and no temporary file behind.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO


def temporary_path(path: Path) -> Path:
    """The hidden name ``path`` is written under before the rename; it keeps the suffix
    (matplotlib and numpy choose a format by it)."""
    return path.with_name(f".{path.name}.tmp{path.suffix}")


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on a clean exit it replaces ``path``.

    Parameters
    ----------
    path
        The file to write; its folder is created when missing.
    mode
        ``"w"`` (text, UTF-8) or ``"wb"`` (bytes).

    Raises
    ------
    OSError
        As the write raised it (a full disk, a read-only folder); the temporary file is
        removed and ``path`` is untouched.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode {mode!r}: expected 'w' or 'wb'")
    path = Path(path)
    tmp = temporary_path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, mode, **({"encoding": "utf-8"} if mode == "w" else {})) as handle:
            yield handle
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: str | os.PathLike, content: str | bytes) -> Path:
    """Write ``content`` (text or bytes) to ``path`` atomically; the path."""
    with atomic_file(path, "wb" if isinstance(content, bytes) else "w") as handle:
        handle.write(content)
    return Path(path)
