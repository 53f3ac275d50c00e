"""The edge classifier (paper §4), its ablations, its inputs and losses, in plain torch.

Importing this package needs the ``train`` extra (torch); the rest of rex does not.
"""

from rex.model.classifier import EdgeClassifier
from rex.model.config import FEATURE_DIMS, ClassifierConfig
from rex.model.inputs import RouteBatch, RouteExample, collate, examples_from_routes
from rex.model.losses import LOSSES, LossConfig, edge_loss

__all__ = [
    "FEATURE_DIMS",
    "LOSSES",
    "ClassifierConfig",
    "EdgeClassifier",
    "LossConfig",
    "RouteBatch",
    "RouteExample",
    "collate",
    "edge_loss",
    "examples_from_routes",
]
