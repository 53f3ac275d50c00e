"""How a shipped classifier labels routes whose coordinates are not on the unit square.

Every classifier is trained on instances in the unit square; users bring VRPLIB files
(coordinates up to 1,000) and tours in longitude and latitude. For each shipped model,
generated test instances of its problem and size are moved into another frame (every
coordinate, and every time window with it, times a factor, then shifted), so that the route
and its travel are the same problem at another scale. The classifier labels each route
three times: on the unit-square original (the reference), on the moved instance as rex reads
it (coordinates moved and scaled back into the unit square, ``rex.problems.coords_scale``),
and on the moved instance read raw (the coordinates as given, the baseline before that
rescaling). It prints each reading's agreement with the reference labels, and how many
routes got one class on every edge.

Usage: ``python bench/classifier_scale.py [--models tsptw20/ec_ce ...] [--instances 40]``
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from rex.errors import RexError
from rex.model import classify, examples_from_routes, load_classifier
from rex.model.shipped import shipped_names
from rex.problems import generate
from rex.problems.coords_scale import in_other_frame
from rex.solvers import make_solver

FRAMES = {  # name -> (factor, shift): a VRPLIB-like frame and a longitude / latitude one
    "x1000 (VRPLIB-like)": (1000.0, (0.0, 0.0)),
    "x0.08 at (135.7, 34.95) (longitude, latitude)": (0.08, (135.7, 34.95)),
}


def labels_of(model, instance, routes, raw: bool = False) -> np.ndarray:
    """The classifier's labels of ``routes``; ``raw``: its coordinates read as given."""
    example = examples_from_routes(instance, routes)
    if raw:
        nodes = example.node_features.copy()
        nodes[:, :2] = instance.coords
        example = dataclasses.replace(example, node_features=nodes)
    return np.concatenate(classify(model, [example])[0].labels)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="*", default=None, help="shipped names (default: all)")
    parser.add_argument("--instances", type=int, default=40)
    parser.add_argument("--seed", type=int, default=9_000_000, help="first instance seed")
    args = parser.parse_args(argv)
    names = args.models or shipped_names()
    try:  # a name that is not shipped: one line naming the shipped ones, before any work
        models = {name: load_classifier(name) for name in names}
    except RexError as exc:
        raise SystemExit(f"classifier_scale: {exc}") from None
    for name, model in models.items():
        problem, customers = model.config.problem, model.trained_customers
        solver = make_solver("pyvrp", iterations=100)
        cases = []
        for seed in range(args.seed, args.seed + args.instances):
            instance = generate(problem, customers, seed)
            routes = solver.solve(instance).routes
            cases.append((instance, routes, labels_of(model, instance, routes)))
        edges = sum(reference.size for _, _, reference in cases)
        print(f"{name}: {args.instances} {problem.upper()}-{customers} routes, {edges} edges")
        for frame, (factor, shift) in FRAMES.items():
            for reading, raw in (("rescaled (rex)", False), ("raw (baseline)", True)):
                same = one_class = 0
                for instance, routes, reference in cases:
                    labels = labels_of(
                        model, in_other_frame(instance, factor, shift), routes, raw=raw
                    )
                    same += int((labels == reference).sum())
                    one_class += int(np.unique(labels).size == 1)
                print(
                    f"  {frame}, {reading}: {100 * same / edges:.1f} % of edges as on the unit "
                    f"square; {one_class} of {len(cases)} routes one class throughout"
                )


if __name__ == "__main__":
    main()
