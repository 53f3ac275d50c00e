"""A small web app for one tour: pick destinations, generate the route, ask why-not questions.

``rex app`` serves it on 127.0.0.1 with Python's own HTTP server (no web
framework, nothing fetched from the internet: routes are drawn on the
destinations' coordinates as SVG). One session per server:

- ``GET /`` the page; ``GET /api/state`` the current state;
- ``POST /api/generate`` ``{"include": [names], "windows": {name: ["hh:mm", "hh:mm"]}}``
  solves the tour over the chosen destinations;
- ``POST /api/ask`` ``{"question": "Why ... after ... instead of ...?"}`` explains;
- ``POST /api/accept`` takes the counterfactual route (destinations it cannot
  reach leave the tour); ``POST /api/keep`` keeps the current route.

Errors are answered as ``{"error": "..."}`` with status 400.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass, field, replace
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

import numpy as np

from rex.errors import RexError
from rex.explain.explanation import Explanation, default_solver, explain
from rex.explain.kyoto import Tour, clock_seconds, kyoto_tour
from rex.explain.llm import llm_question, llm_text
from rex.explain.questions import parse_question
from rex.explain.text import Units, template_text
from rex.problems.tsptw import TSPTWInstance


@dataclass
class Session:
    """What the user has built so far."""

    tour: Tour
    use_llm: bool = False
    include: list[int] = field(default_factory=list)  # nodes of the full tour, depot first
    windows: np.ndarray | None = None
    routes: tuple | None = None
    intentions: list | None = None
    pending: Explanation | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self.include = list(range(self.tour.instance.num_nodes))
        self.windows = self.tour.instance.windows.copy()

    # ---- the tour restricted to the chosen destinations
    def sub_tour(self) -> Tour:
        full = self.tour.instance
        instance = TSPTWInstance(
            coords=full.coords,
            travel_time=full.travel_time,
            windows=self.windows,
            service_time=full.service_time,
        ).subset(self.include)
        names = tuple(self.tour.names[i] for i in self.include)
        remarks = tuple(self.tour.remarks[i] for i in self.include)
        return replace(self.tour, instance=instance, names=names, remarks=remarks)

    def generate(self, include: list[str] | None, windows: dict | None) -> dict:
        names = list(self.tour.names)
        if include is not None:
            unknown = [n for n in include if n not in names]
            if unknown:
                raise RexError(f"unknown destinations {unknown}; known: {names}")
            self.include = [0, *sorted(names.index(n) for n in include if names.index(n) != 0)]
        for name, (low, high) in (windows or {}).items():
            if name not in names:
                raise RexError(f"unknown destination {name!r} in windows")
            start = self.tour.start_clock
            self.windows[names.index(name)] = [
                max(0, clock_seconds(low) - start),
                clock_seconds(high) - start,
            ]
        tour = self.sub_tour()
        self.routes = default_solver().solve(tour.instance).routes
        self.intentions = None
        self.pending = None
        return self.state()

    def ask(self, question: str) -> dict:
        if self.routes is None:
            raise RexError("generate a route first")
        tour = self.sub_tour()
        if self.use_llm:
            parsed = llm_question(question, self.routes[0], tour.names)
        else:
            parsed = parse_question(question, self.routes[0], tour.names)
        units = Units(tour.clock, tour.remarks)
        e = explain(tour.instance, self.routes, parsed, names=tour.names)
        written = llm_text(e, units) if self.use_llm else None
        self.pending = e
        self.intentions = [i.intention for i in e.actual.intentions[0]]
        return {
            **self.state(),
            "text": written.text if written else template_text(e, units),
            "notice": written.notice if written else None,
            "counterfactual": self._route_view(
                tour, e.counterfactual_routes[0], [i.intention for i in e.cf.intentions[0]]
            ),
            "explained_step": parsed.step,
            "missed": [tour.names[v] for v in e.comparison.newly_missed_if_cf],
        }

    def accept(self) -> dict:
        if self.pending is None:
            raise RexError("there is no counterfactual route to accept; ask a question first")
        e, tour = self.pending, self.sub_tour()
        visited = sorted({v for r in e.counterfactual_routes for v in r})
        local_to_full = [self.include[i] for i in visited]
        remap = {v: k for k, v in enumerate(visited)}
        self.include = local_to_full
        self.routes = tuple(tuple(remap[v] for v in r) for r in e.counterfactual_routes)
        self.intentions = [i.intention for i in e.cf.intentions[0]]
        self.pending = None
        return {
            **self.state(),
            "dropped": sorted(set(tour.names) - {tour.names[v] for v in visited}),
        }

    def keep(self) -> dict:
        self.pending = None
        return self.state()

    def _route_view(self, tour: Tour, route, intentions) -> dict:
        evaluation = tour.instance.evaluate([route])
        states = evaluation.states[0]
        return {
            "stops": [tour.names[v] for v in route],
            "arrivals": [tour.clock(a) for a in states.arrival],
            "starts": [tour.clock(t) for t in states.time],
            "intentions": intentions,  # class names, or None before any question
            "travel": Units(tour.clock).duration(float(evaluation.length)),
        }

    def state(self) -> dict:
        tour = self.sub_tour()
        destinations = [
            {
                "name": self.tour.names[i],
                "open": self.tour.clock(self.windows[i][0]),
                "close": self.tour.clock(self.windows[i][1]),
                "stay_hours": float(self.tour.instance.service_time[i]) / 3600,
                "remarks": self.tour.remarks[i],
                "included": i in self.include,
                "x": float(self.tour.instance.coords[i][0]),
                "y": float(self.tour.instance.coords[i][1]),
            }
            for i in range(self.tour.instance.num_nodes)
        ]
        route = None
        if self.routes is not None:
            route = self._route_view(tour, self.routes[0], self.intentions)
        return {"destinations": destinations, "route": route}


def _page() -> bytes:
    return resources.files("rex.explain").joinpath("static", "app.html").read_bytes()


def make_handler(session: Session):
    """The request handler bound to one session."""

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):  # quiet: the app prints its address once
            pass

        def _send(self, status: int, body: bytes, kind: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, data: dict) -> None:
            self._send(status, json.dumps(data).encode(), "application/json")

        def do_GET(self):
            if self.path in ("/", "/index.html"):
                self._send(200, _page(), "text/html; charset=utf-8")
            elif self.path == "/api/state":
                with session.lock:
                    self._json(200, session.state())
            else:
                self._json(404, {"error": f"no page {self.path}"})

        def do_POST(self):
            try:
                length = int(self.headers.get("Content-Length") or 0)
                body = json.loads(self.rfile.read(length) or b"{}")
                with session.lock:
                    if self.path == "/api/generate":
                        answer = session.generate(body.get("include"), body.get("windows"))
                    elif self.path == "/api/ask":
                        answer = session.ask(str(body.get("question", "")))
                    elif self.path == "/api/accept":
                        answer = session.accept()
                    elif self.path == "/api/keep":
                        answer = session.keep()
                    else:
                        self._json(404, {"error": f"no endpoint {self.path}"})
                        return
                self._json(200, answer)
            except (RexError, ValueError, KeyError, TypeError) as exc:
                self._json(400, {"error": str(exc)})

    return Handler


def serve(port: int = 8501, use_llm: bool = False, tour: Tour | None = None) -> ThreadingHTTPServer:
    """A server on 127.0.0.1:``port`` (0: any free port); call ``serve_forever`` on it."""
    session = Session(tour or kyoto_tour(), use_llm=use_llm)
    return ThreadingHTTPServer(("127.0.0.1", port), make_handler(session))
