"""Dihedral augmentation: distances and labels kept, inputs moved, padding and bad data refused."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from rex.annotate import annotate  # noqa: E402
from rex.errors import RexError  # noqa: E402
from rex.model import collate, examples_from_routes  # noqa: E402
from rex.model.augment import augment_dihedral, dihedral_coordinates  # noqa: E402
from rex.problems import generate  # noqa: E402
from rex.problems.tsptw import TSPTWInstance  # noqa: E402
from tests.conftest import feasible_route  # noqa: E402


def moved(coords: np.ndarray, which: int) -> np.ndarray:
    tensor = torch.tensor(coords[None], dtype=torch.float64)
    return dihedral_coordinates(tensor, torch.tensor([which]))[0].numpy()


def pairwise(coords: np.ndarray) -> np.ndarray:
    return np.linalg.norm(coords[:, None] - coords[None], axis=-1)


def test_the_eight_symmetries_are_distinct_and_keep_every_distance():
    """Eight different images of one point set, each with the same distance matrix."""
    coords = np.random.default_rng(3).uniform(size=(9, 2))
    images = [moved(coords, k) for k in range(8)]
    assert np.allclose(images[0], coords)
    for a, b in itertools.combinations(images, 2):
        assert not np.allclose(a, b)
    for image in images:
        assert np.allclose(pairwise(image), pairwise(coords), atol=1e-12)
        assert image.min() >= 0 and image.max() <= 1


def test_labels_of_a_route_are_the_same_under_every_symmetry(rng):
    """The exact annotator gives a TSPTW route the same labels on all eight moved instances."""
    instance = generate("tsptw", 8, 21)
    route = feasible_route(instance, rng, 21)
    labels = annotate(instance, [route], "exact").labels
    assert len({label for seq in labels for label in seq}) == 2  # both classes occur
    for k in range(1, 8):
        image = TSPTWInstance(coords=moved(instance.coords, k), windows=instance.windows)
        assert annotate(image, [route], "exact").labels == labels, f"symmetry {k}"


def test_a_batch_moves_only_coordinates_of_real_nodes_and_repeats_with_its_seed():
    """Windows and padding untouched; the same generator seed draws the same symmetries."""
    small, large = generate("tsptw", 4, 1), generate("tsptw", 7, 2)
    batch = collate(
        [
            examples_from_routes(small, [(0, 1, 2, 3, 4, 0)]),
            examples_from_routes(large, [(0, 1, 2, 3, 4, 5, 6, 7, 0)]),
        ]
        * 4
    )
    first = augment_dihedral(batch, torch.Generator().manual_seed(5))
    again = augment_dihedral(batch, torch.Generator().manual_seed(5))
    assert torch.equal(first.graphs, again.graphs)
    assert torch.equal(first.graphs[..., 2:], batch.graphs[..., 2:])
    assert not torch.equal(first.graphs[..., :2], batch.graphs[..., :2])
    assert torch.all(first.graphs[~batch.node_mask] == 0)
    assert torch.equal(first.tails, batch.tails) and torch.equal(first.states, batch.states)


def test_an_instance_at_another_scale_is_augmented_inside_the_unit_square():
    """Coordinates 0..100 are read scaled into the unit square, so its symmetries keep them there."""
    inst = generate("tsptw", 4, 1)
    far = TSPTWInstance(coords=inst.coords * 100, windows=inst.windows * 100)
    batch = collate([examples_from_routes(far, [(0, 1, 2, 3, 4, 0)])])
    moved = augment_dihedral(batch, torch.Generator().manual_seed(0)).graphs[..., :2]
    real = moved[batch.node_mask]
    assert real.min() >= 0 and real.max() <= 1


def test_coordinate_features_outside_the_unit_square_are_refused_by_value():
    """Features built by hand at 0..100 would leave the data's range: a clear error naming it."""
    inst = generate("tsptw", 4, 1)
    example = examples_from_routes(inst, [(0, 1, 2, 3, 4, 0)])
    nodes = example.node_features.copy()
    nodes[:, :2] *= 100
    batch = collate([dataclasses.replace(example, node_features=nodes)])
    with pytest.raises(RexError, match=r"unit square .* node at .*\.\. 9\d\.\d+"):
        augment_dihedral(batch, torch.Generator().manual_seed(0))
