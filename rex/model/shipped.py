"""Trained classifiers shipped with the repository, loadable by name (``tsptw20/ec_ce``).

The repository's ``models/`` folder holds one folder per shipped classifier,
``models/<table>/<variant>/`` with ``classifier.pt`` (its weights), ``model.json``
(what it is and the figures it must reproduce) and ``README.md`` (its model card).
``REX_MODELS`` points elsewhere (an installed copy, a user's own folder).
"""

from __future__ import annotations

import os
from pathlib import Path

from rex.errors import RexError

#: the variant a bare table name (``tsptw20``) means
DEFAULT_VARIANT = "ec_ce"


def models_dir() -> Path:
    """The shipped models' folder: ``$REX_MODELS``, else the repository's ``models/``."""
    given = os.environ.get("REX_MODELS")
    return Path(given) if given else Path(__file__).resolve().parents[2] / "models"


def shipped_names() -> list[str]:
    """Every shipped classifier's name (``<table>/<variant>``) that has its weights."""
    root = models_dir()
    return sorted(str(path.parent.relative_to(root)) for path in root.glob("*/*/classifier.pt"))


def shipped_dir(name: str) -> Path:
    """The folder of shipped classifier ``name`` (``tsptw20/ec_ce``; ``tsptw20`` means ec_ce).

    Raises
    ------
    RexError
        When no shipped classifier has that name; the message lists the shipped ones
        (and what the name's folder says when it is there without weights).
    """
    parts = name.strip("/").split("/")
    if len(parts) == 1:
        parts.append(DEFAULT_VARIANT)
    if len(parts) != 2 or not all(parts):
        raise RexError(f"bad model name {name!r}: expected <table>/<variant>, e.g. tsptw20/ec_ce")
    folder = models_dir() / parts[0] / parts[1]
    if (folder / "classifier.pt").exists():
        return folder
    note = ""
    readme = folder.parent / "README.md"
    if readme.exists():
        note = f" ({readme} says why)"
    available = ", ".join(shipped_names()) or "none"
    raise RexError(
        f"no shipped classifier {'/'.join(parts)!r} in {models_dir()}{note}; shipped: {available}"
    )
