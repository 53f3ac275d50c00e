"""The edge classifier (paper §4), its ablations, its inputs and losses, in plain torch.

Using the classifier needs the ``train`` extra (torch); the rest of rex does not. Names are
imported on first use, so that reading a model or loss *config* (``rex.model.config``,
``rex.model.loss_config``) does not pay torch's import: the status command and the tables
read configs without running a model.
"""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the submodule that defines it
_EXPORTS = {
    "FEATURE_DIMS": "config",
    "ClassifierConfig": "config",
    "LOSSES": "loss_config",
    "LossConfig": "loss_config",
    "examples_from_many": "bulk_inputs",
    "EdgeClassifier": "classifier",
    "load_classifier": "classifier",
    "save_classifier": "classifier",
    "RouteBatch": "inputs",
    "RouteExample": "inputs",
    "collate": "inputs",
    "examples_from_routes": "inputs",
    "edge_loss": "losses",
    "Intentions": "predict",
    "classify": "predict",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import the submodule that defines ``name`` and return it (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'rex.model' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"rex.model.{module}"), name)
    globals()[name] = value  # later lookups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
