"""Instance files: JSON (human-editable) and NPZ (compact), both lossless.

JSON format: one object with ``"problem"`` (``tsp``, ``tsptw``, ``pctsp``,
``pctsptw`` or ``cvrp``) and the instance fields as nested lists or numbers,
e.g. ``{"problem": "cvrp", "coords": [[0.5, 0.5], ...], "demands": [0, 3, ...],
"capacity": 30}``. Floats are written with Python's shortest round-trip
representation, so reading a file back gives the same bits. NPZ format: one
array per field plus a string array ``problem``.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from rex.atomic import atomic_file, write_atomic
from rex.errors import InstanceError
from rex.problems import instance_from_dict
from rex.problems.base import RoutingInstance


def save_instance(instance: RoutingInstance, path: str | os.PathLike) -> Path:
    """Write ``instance`` to ``path`` (``.json`` or ``.npz``) atomically."""
    path = Path(path)
    data = instance.to_dict()
    if path.suffix in (".vrp", ".tsp"):
        from rex.problems.standard_files import write_standard

        return write_standard(instance, path, scale=1_000_000)
    if path.suffix not in (".json", ".npz"):
        raise InstanceError(f"instance file {str(path)!r} must end in .json, .npz, .vrp or .tsp")
    try:
        if path.suffix == ".json":
            payload = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in data.items()}
            write_atomic(path, json.dumps(payload, indent=1) + "\n")
        else:
            with atomic_file(path, "wb") as f:
                np.savez(f, **{k: np.asarray(v) for k, v in data.items()})
    except OSError as exc:  # a full disk or a read-only folder: nothing half-written is left
        raise InstanceError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
    return path


def load_instance(path: str | os.PathLike) -> RoutingInstance:
    """Read an instance: rex's ``.json`` / ``.npz`` (module docstring), VRPLIB ``.vrp`` or
    TSPLIB ``.tsp`` (:mod:`rex.problems.standard_files`)."""
    from rex.problems.standard_files import STANDARD_SUFFIXES, read_standard

    path = Path(path)
    if not path.is_file():
        raise InstanceError(f"instance file {str(path)!r} does not exist")
    if path.suffix.lower() in STANDARD_SUFFIXES:
        return read_standard(path)
    try:
        if path.suffix == ".json":
            data = json.loads(path.read_text())
            if not isinstance(data, dict):
                raise InstanceError(f"{path}: expected a JSON object, got {type(data).__name__}")
            data = {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in data.items()}
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as archive:
                data = {k: archive[k] for k in archive.files}
            data["problem"] = str(data.get("problem", ""))
        else:
            raise InstanceError(
                f"instance file {str(path)!r} must end in .json, .npz, .vrp or .tsp"
            )
    except (json.JSONDecodeError, zipfile.BadZipFile, ValueError, OSError) as exc:
        if isinstance(exc, InstanceError):
            raise
        raise InstanceError(f"cannot read instance file {str(path)!r}: {exc}") from None
    return instance_from_dict(data)
