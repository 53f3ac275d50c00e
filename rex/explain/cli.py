"""``rex explain``: answer a why-not question in text (or JSON) and draw both routes."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from rex.annotate import ANNOTATORS
from rex.cli_args import instance_args, instance_from_args, route_args, routes_from_args
from rex.counterfactual import WhyNotQuestion
from rex.errors import RexError


def register(sub) -> None:
    """Add the ``explain`` sub-command to the ``rex`` parser."""
    parser = sub.add_parser("explain", help="explain an edge against a why-not alternative")
    parser.add_argument("question", nargs="?", help="a question in words (with --demo or names)")
    parser.add_argument("--demo", choices=("kyoto",), help="use a packaged tour")
    _tour_args(parser)
    instance_args(parser)
    route_args(parser)
    parser.add_argument("--vehicle", type=int, default=0, help="vehicle index (CVRP)")
    parser.add_argument("--step", type=int, help="1-based step of the actual edge")
    parser.add_argument("--node", type=int, help="the alternative next node")
    parser.add_argument(
        "--classifier",
        help="trained run directory, classifier.pt, an MLflow models:/ URI, or the name of a "
        "shipped classifier (tsptw20, tsptw20/ec_scbce)",
    )
    parser.add_argument(
        "--annotator",
        default="exact",
        choices=ANNOTATORS,
        help="labels the edges' intentions when no --classifier is given (default: exact)",
    )
    parser.add_argument("--llm", action="store_true", help="write the text with the configured LLM")
    parser.add_argument("--json", action="store_true", help="print the explanation as JSON")
    parser.add_argument(
        "--format",
        choices=("text", "markdown"),
        default="text",
        help="plain text for a terminal (default) or the Markdown the app renders",
    )
    parser.add_argument(
        "--picture", help="draw both routes into this file (.png or .svg); none when not given"
    )
    parser.add_argument(
        "--no-picture", action="store_true", help="draw no picture (the default without --picture)"
    )
    parser.set_defaults(handler=run)

    app = sub.add_parser("app", help="serve the tour app on 127.0.0.1")
    app.add_argument(
        "--port", type=int, default=8501, help="port on 127.0.0.1 (default 8501; 0: any free one)"
    )
    app.add_argument(
        "--llm", action="store_true", help="write explanations with the configured LLM"
    )
    app.add_argument(
        "--classifier",
        help="label intentions with this classifier (as rex explain takes it: a shipped name "
        "such as tsptw20, a run directory, classifier.pt or models:/ URI); default: exact",
    )
    _tour_args(app)
    app.set_defaults(handler=run_app)


def _tour_args(parser) -> None:
    parser.add_argument(
        "--tour",
        help="your own tour: a destinations CSV (name, lat, lng, open, close, stay_hours[, "
        "remarks]; the start first); needs --travel-time",
    )
    parser.add_argument(
        "--travel-time", help="travel-time CSV (origin, <names>...; seconds) for --tour"
    )


def _tour(args):
    """The tour --tour/--travel-time name, the Kyoto demo, or None."""
    from rex.explain.kyoto import kyoto_tour, read_tour

    if bool(args.tour) != bool(args.travel_time):
        raise RexError("--tour and --travel-time go together (destinations and their travel times)")
    if args.tour:
        return read_tour(args.tour, args.travel_time)
    return kyoto_tour() if getattr(args, "demo", None) == "kyoto" else None


def run_app(args) -> None:
    """Serve the app until interrupted."""
    from rex.explain.app import serve

    if not 0 <= args.port <= 65535:
        raise RexError(f"--port {args.port}: expected 0..65535 (0: any free port)")
    server = serve(
        args.port, use_llm=args.llm, tour=_tour(args), classifier=_classifier(args.classifier)
    )
    host, port = server.server_address[:2]
    print(f"rex app on http://{host}:{port}/ (Ctrl-C stops it)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()


def _classifier(path: str | None):
    if path is None:
        return None
    target = Path(path)
    if not path.startswith("models:/") and not target.exists():
        # a name, or a file that is not there: resolved (or refused) before torch's import
        if path.endswith(".pt"):
            raise RexError(f"--classifier {path}: no such file")
        from rex.model.shipped import shipped_dir

        target = shipped_dir(path)
    from rex.model import load_classifier

    if path.startswith("models:/"):
        # the registry is the pipeline's (MLflow): it lends its loader through an entry point
        from importlib.metadata import entry_points

        loaders = list(entry_points(group="rex.model_loaders"))
        if not loaders:
            raise RexError(f"{path}: MLflow model URIs need rex's train extra (MLflow)")
        return loaders[0].load()(path)
    return load_classifier(target / "classifier.pt" if target.is_dir() else target)


def run(args) -> dict | None:
    """Handle ``rex explain``; prints text itself (returns None) unless ``--json``."""
    from rex.explain.explanation import default_solver, explain
    from rex.explain.llm import llm_text
    from rex.explain.questions import parse_question
    from rex.explain.text import Units, plain_text, template_text

    classifier = _classifier(args.classifier)  # a bad name fails before any solve
    solver = default_solver()
    names, units, deadline = None, Units(), None
    tour = _tour(args)
    if tour is not None:
        instance, names, units = tour.instance, tour.names, Units(tour.clock, tour.remarks)
        routes = (
            solver.solve(instance).routes if not args.route else routes_from_args(args, instance)
        )
    else:
        instance = instance_from_args(args)
        routes = routes_from_args(args, instance)
    if args.question:
        if names is None:
            names = tuple(f"node {i}" for i in range(instance.num_nodes))
        if args.llm:  # the LLM reads the question too; its JSON answer is validated
            from rex.explain.llm import answer_deadline, llm_question

            deadline = answer_deadline()  # one, for the question and the text
            question = llm_question(
                args.question, routes[args.vehicle], names, vehicle=args.vehicle, deadline=deadline
            )
        else:
            question = parse_question(args.question, routes[args.vehicle], names, args.vehicle)
    elif args.step is not None and args.node is not None:
        question = WhyNotQuestion(args.vehicle, args.step, args.node)
    else:
        raise RexError("ask a question in words, or give --step and --node")
    explanation = explain(
        instance,
        routes,
        question,
        solver=solver,
        classifier=classifier,
        annotator=args.annotator,
        names=names,
        clock=tour.clock if tour is not None else None,
    )
    written = llm_text(explanation, units, deadline=deadline) if args.llm else None
    text = written.text if written else template_text(explanation, units)
    picture = None
    if args.picture and not args.no_picture and instance.coords is not None:
        from rex.explain.pictures import draw_explanation

        picture = str(draw_explanation(explanation, args.picture, units))
    if args.json:
        return {
            "question": asdict(question),
            "actual_routes": [list(r) for r in explanation.actual_routes],
            "counterfactual_routes": [list(r) for r in explanation.counterfactual_routes],
            "actual": _plain(asdict(explanation.actual)),
            "counterfactual": _plain(asdict(explanation.cf)),
            "comparison": _plain(asdict(explanation.comparison)),
            "intention_source": explanation.intention_source,
            "size_note": explanation.size_note,
            "scale_note": explanation.scale_note,
            "text": text,
            "writer": written.writer if written else "template",
            "notice": written.notice if written else None,
            "picture": picture,
        }
    if written and written.notice:
        print(f"[{written.notice}]\n")
    print(text if args.format == "markdown" else plain_text(text))
    if picture:
        print(f"picture: {picture}")
    return None


def _plain(value):
    """JSON-safe copy (tuples to lists, numpy scalars to floats)."""
    return json.loads(json.dumps(value, default=float))
