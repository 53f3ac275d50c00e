"""The edge classifier (paper §4), its ablations, its inputs and losses, in plain torch.

Importing this package needs the ``train`` extra (torch); the rest of rex does not.
"""

from rex.model.bulk_inputs import examples_from_many
from rex.model.classifier import EdgeClassifier, load_classifier, save_classifier
from rex.model.config import FEATURE_DIMS, ClassifierConfig
from rex.model.inputs import RouteBatch, RouteExample, collate, examples_from_routes
from rex.model.losses import LOSSES, LossConfig, edge_loss
from rex.model.predict import Intentions, classify

__all__ = [
    "FEATURE_DIMS",
    "LOSSES",
    "ClassifierConfig",
    "EdgeClassifier",
    "Intentions",
    "LossConfig",
    "RouteBatch",
    "RouteExample",
    "classify",
    "collate",
    "edge_loss",
    "examples_from_many",
    "examples_from_routes",
    "load_classifier",
    "save_classifier",
]
