"""Label settings against the shipped ones on the same routes, exact labels only where they differ.

``python bench/label_candidates.py --problem tsptw50 --routes 60 --candidate
'annotator_options.move_type=3 annotator_options.best_known=true'`` routes the first
instances of the shipped config once (as its shards do), labels each route with the shipped
annotator and with every candidate (dataset-config overrides, as ``bench/dataset_cost.py``
takes them), and times the labels (CPU seconds, ``process_time``). Exact labels, the
audit's reference, cost seconds per route at N = 50; they are computed only for the routes
where a candidate's labels differ from the shipped ones, which is all that decides how the
two compare against exact labels: on every other edge both are right or both are wrong.
``--exact-all`` labels every route exactly too, for each setting's absolute agreement.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

from dataset_cost import shipped  # bench/, beside this script

from pipeline.dataset.samples import ShardTools, label_rules
from rex.annotate import annotate, make_annotator
from rex.problems import generate


@dataclass
class Tally:
    """One setting's figures over the routes."""

    seconds: float = 0.0
    differing: int = 0  # edges whose label differs from the shipped one
    wrong_where_differing: int = 0  # of those, the ones exact labels say this setting got wrong
    shipped_wrong_where_differing: int = 0
    wrong: int = 0  # against exact, on every edge (--exact-all only)


def _flat(labels) -> list[int]:
    return [y for route in labels.labels for y in route]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="tsptw50", help="shipped dataset config name")
    parser.add_argument("--routes", type=int, default=40)
    parser.add_argument("--first", type=int, default=0, help="index of the first instance")
    parser.add_argument(
        "--candidate", action="append", default=[], help="space-separated config overrides"
    )
    parser.add_argument("--exact-all", action="store_true", help="label every route exactly")
    args = parser.parse_args()

    config = shipped(args.problem)
    tools = ShardTools.for_config(config)
    settings = {"shipped": tools.annotator}
    for text in args.candidate:
        settings[text] = ShardTools.for_config(shipped(args.problem, text.split())).annotator
    exact = make_annotator(config.audit.annotator, **label_rules(config))
    tallies = {name: Tally() for name in settings}
    edges = 0
    for i in range(args.first, args.first + args.routes):
        instance = generate(config.problem, config.customers, config.seed + i)
        solution = tools.solver.solve(instance)
        labels = {}
        for name, annotator in settings.items():
            started = time.process_time()
            labels[name] = _flat(annotate(instance, solution, annotator))
            tallies[name].seconds += time.process_time() - started
        base = labels["shipped"]
        edges += len(base)
        if not args.exact_all and all(labels[name] == base for name in settings):
            continue
        truth = _flat(annotate(instance, solution, exact))
        for name, tally in tallies.items():
            mine = labels[name]
            tally.wrong += sum(a != b for a, b in zip(mine, truth, strict=True))
            for k, (a, b) in enumerate(zip(mine, base, strict=True)):
                if a != b:
                    tally.differing += 1
                    tally.wrong_where_differing += a != truth[k]
                    tally.shipped_wrong_where_differing += b != truth[k]
    shipped_seconds = tallies["shipped"].seconds
    print(
        f"{args.problem}: {args.routes} routes, {edges} edges; labels in CPU ms per route "
        f"(process_time); exact labels {'on every route' if args.exact_all else 'where labels differ'}"
    )
    for name, tally in tallies.items():
        line = (
            f"  {name:70s} {1000 * tally.seconds / args.routes:7.1f} ms/route "
            f"x{shipped_seconds / tally.seconds:4.2f}"
        )
        if name != "shipped":
            net = tally.wrong_where_differing - tally.shipped_wrong_where_differing
            line += (
                f" | {tally.differing} edges differ from shipped: candidate wrong "
                f"{tally.wrong_where_differing}, shipped wrong {tally.shipped_wrong_where_differing}"
                f" (net {net:+d} = {100 * net / edges:+.3f} pp of agreement with exact)"
            )
        if args.exact_all:
            line += f" | agrees with exact {100 * (1 - tally.wrong / edges):.2f} %"
        print(line)


if __name__ == "__main__":
    main()
