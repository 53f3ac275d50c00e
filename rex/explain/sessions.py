"""What each browser of the app has built: its destinations, hours, route and question.

:class:`Session` holds one browser's state and every change to it (validated first,
assigned last); :class:`Sessions` maps browsers (a cookie) to their session.
"""

from __future__ import annotations

import secrets
import threading
from dataclasses import dataclass, field, replace

import numpy as np

from rex.errors import RexError
from rex.explain.explanation import Explanation, default_solver, explain
from rex.explain.kyoto import Tour, clock_seconds
from rex.explain.llm import answer_deadline, llm_question, llm_text
from rex.explain.questions import parse_question
from rex.explain.text import Units, template_text
from rex.problems.tsptw import TSPTWInstance

MAX_SESSIONS = 64  # browsers remembered; the oldest is forgotten first


@dataclass
class Session:
    """What one browser has built so far.

    Every change is validated and computed first and assigned last, so a
    request that fails leaves the session as it was. Questions are answered
    outside the lock (an LLM call may take seconds); the answer is kept only if
    the route did not change meanwhile.
    """

    tour: Tour
    use_llm: bool = False
    classifier: object | None = None  # labels the intentions; None: the exact annotator
    include: list[int] = field(default_factory=list)  # nodes of the full tour, depot first
    windows: np.ndarray | None = None
    routes: tuple | None = None
    intentions: list | None = None
    pending: Explanation | None = None
    version: int = 0  # bumped by every change of the route or the tour
    lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self.include = list(range(self.tour.instance.num_nodes))
        self.windows = self.tour.instance.windows.copy()

    def run(self, method, *args) -> dict:
        """``method(*args)`` under the session lock."""
        with self.lock:
            return method(*args)

    def current(self) -> dict:
        """The state, read under the lock."""
        return self.run(self.state)

    # ---- the tour restricted to the chosen destinations
    def sub_tour(self, include=None, windows=None) -> Tour:
        full = self.tour.instance
        include = self.include if include is None else include
        instance = TSPTWInstance(
            coords=full.coords,
            travel_time=full.travel_time,
            windows=self.windows if windows is None else windows,
            service_time=full.service_time,
        ).subset(include)
        names = tuple(self.tour.names[i] for i in include)
        remarks = tuple(self.tour.remarks[i] for i in include)
        return replace(self.tour, instance=instance, names=names, remarks=remarks)

    def _parse_include(self, include) -> list[int]:
        names = list(self.tour.names)
        if include is None:
            return list(self.include)
        if not isinstance(include, list) or not all(isinstance(n, str) for n in include):
            raise RexError("include must be a list of destination names")
        unknown = [n for n in include if n not in names]
        if unknown:
            raise RexError(f"unknown destinations {unknown}; known: {names[1:]}")
        chosen = sorted({names.index(n) for n in include if names.index(n) != 0})
        if not chosen:
            raise RexError("Choose at least one destination to visit.")
        return [0, *chosen]

    def _parse_windows(self, windows) -> np.ndarray:
        names, start = list(self.tour.names), self.tour.start_clock
        parsed = self.windows.copy()
        if windows is None:
            return parsed
        if not isinstance(windows, dict):
            raise RexError('windows must map destination names to ["HH:MM", "HH:MM"]')
        for name, window in windows.items():
            if name not in names:
                raise RexError(f"unknown destination {name!r} in windows; known: {names[1:]}")
            if not isinstance(window, list | tuple) or len(window) != 2:
                raise RexError(f'{name}: expected ["HH:MM", "HH:MM"], got {window!r}')
            low, high = (clock_seconds(t) - start for t in window)
            if low > high:
                raise RexError(f"{name}: opens at {window[0]}, after it closes at {window[1]}")
            if high < 0:
                raise RexError(
                    f"{name}: closes at {window[1]}, before the tour starts at {self.tour.clock(0)}"
                )
            parsed[names.index(name)] = [max(0, low), high]
        return parsed

    def generate(self, include, windows) -> dict:
        include, windows = self._parse_include(include), self._parse_windows(windows)
        tour = self.sub_tour(include, windows)
        try:
            routes = default_solver().solve(tour.instance).routes
        except RexError as exc:
            raise RexError(self._why_no_route(tour)) from exc
        self.include, self.windows, self.routes = include, windows, routes
        self.intentions, self.pending = None, None
        self.version += 1
        return self.state()

    @staticmethod
    def _why_no_route(tour: Tour) -> str:
        """The failure in the user's terms: which stop's hours cannot be met."""
        inst = tour.instance
        late = [
            j
            for j in range(1, inst.num_nodes)
            if inst.windows[0, 0] + inst.earliest_transit[0, j] > inst.windows[j, 1] + 1e-9
        ]
        if late:
            j = late[0]
            return (
                f"{tour.names[j]} cannot be reached before it closes at "
                f"{tour.clock(inst.windows[j, 1])}: the earliest arrival is "
                f"{tour.clock(inst.windows[0, 0] + inst.earliest_transit[0, j])}. "
                "Widen its hours or leave it out."
            )
        return (
            "No order of the chosen destinations meets every opening time. "
            "Widen some hours or leave a destination out."
        )

    def answer(self, question: str) -> dict:
        """Explain ``question`` about the current route (computed outside the lock)."""
        with self.lock:
            if self.routes is None:
                raise RexError("generate a route first")
            tour, routes, version = self.sub_tour(), self.routes, self.version
        # one deadline for the whole answer: reading the question and writing the text
        deadline = answer_deadline() if self.use_llm else None
        parsed = self._parse_question(question, tour, routes, deadline)
        units = Units(tour.clock, tour.remarks)
        e = explain(
            tour.instance,
            routes,
            parsed,
            names=tour.names,
            clock=tour.clock,
            classifier=self.classifier,
        )
        written = llm_text(e, units, deadline=deadline) if self.use_llm else None
        with self.lock:
            if version != self.version:
                raise RexError("the route changed while the question was answered; ask again")
            self.pending = e
            self.intentions = [i.intention for i in e.actual.intentions[0]]
            state = self.state()
        return {
            **state,
            "text": written.text if written else template_text(e, units),
            "notice": written.notice if written else None,
            "counterfactual": self._route_view(
                tour, e.counterfactual_routes[0], [i.intention for i in e.cf.intentions[0]]
            ),
            "explained_step": parsed.step,
            "missed": [tour.names[v] for v in e.comparison.newly_missed_if_cf],
        }

    def _parse_question(self, question: str, tour: Tour, routes, deadline: float | None):
        try:
            if self.use_llm:
                return llm_question(question, routes[0], tour.names, deadline=deadline)
            return parse_question(question, routes[0], tour.names)
        except RexError as exc:
            # a destination of the full tour that the user left out: say so, not "unknown"
            left_out = [
                self.tour.names[i]
                for i in range(1, self.tour.instance.num_nodes)
                if i not in self.include and self.tour.names[i].lower() in question.lower()
            ]
            if left_out:
                raise RexError(
                    f"{left_out[0]} is not in the tour: tick it and generate the route first"
                ) from exc
            raise

    def accept(self) -> dict:
        if self.pending is None:
            raise RexError("there is no counterfactual route to accept; ask a question first")
        e, tour = self.pending, self.sub_tour()
        visited = sorted({v for r in e.counterfactual_routes for v in r})
        remap = {v: k for k, v in enumerate(visited)}
        self.include = [self.include[i] for i in visited]
        self.routes = tuple(tuple(remap[v] for v in r) for r in e.counterfactual_routes)
        self.intentions = [i.intention for i in e.cf.intentions[0]]
        self.pending = None
        self.version += 1
        return {
            **self.state(),
            "dropped": sorted(set(tour.names) - {tour.names[v] for v in visited}),
        }

    def keep(self) -> dict:
        self.pending = None
        return self.state()

    def reset(self) -> dict:
        """Back to the packaged tour: every destination, its own hours, no route."""
        self.include = list(range(self.tour.instance.num_nodes))
        self.windows = self.tour.instance.windows.copy()
        self.routes = self.intentions = self.pending = None
        self.version += 1
        return self.state()

    def _route_view(self, tour: Tour, route, intentions) -> dict:
        """A route as the page shows it: stops with their itinerary, edge intentions, travel."""
        inst = tour.instance
        evaluation = inst.evaluate([route])
        states = evaluation.states[0]
        windows, stay = inst.windows[list(route)], inst.service_time[list(route)]
        late = [bool(a > w[1] + 1e-6) for a, w in zip(states.arrival, windows, strict=True)]
        return {
            "stops": [tour.names[v] for v in route],
            "arrivals": [tour.clock(a) for a in states.arrival],
            "starts": [tour.clock(t) for t in states.time],
            "departures": [tour.clock(t + d) for t, d in zip(states.time, stay, strict=True)],
            "waits": [
                round(float(t - a) / 60) for t, a in zip(states.time, states.arrival, strict=True)
            ],
            "stays": [round(float(d) / 60) for d in stay],
            "windows": [[tour.clock(w[0]), tour.clock(w[1])] for w in windows],
            "late": late,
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


class Sessions:
    """One :class:`Session` per browser (a cookie); cookie-less API clients share one."""

    def __init__(self, tour: Tour, use_llm: bool, classifier=None) -> None:
        self.tour, self.use_llm, self.classifier = tour, use_llm, classifier
        self.lock = threading.Lock()
        self.by_token: dict[str, Session] = {}
        self.shared = self._session()

    def _session(self) -> Session:
        return Session(self.tour, use_llm=self.use_llm, classifier=self.classifier)

    def known(self, token: str | None) -> bool:
        """Whether ``token`` names a live session."""
        with self.lock:
            return token is not None and token in self.by_token

    def resolve(self, token: str | None) -> tuple[Session, str | None]:
        """The session of ``token``, and a new cookie when ``token`` names none: a browser
        whose session expired (evicted, or the app restarted) gets a fresh session of its own,
        never the shared one of cookie-less clients."""
        if token is None:
            return self.shared, None
        with self.lock:
            if token in self.by_token:
                return self.by_token[token], None
        cookie, session = self.new()
        return session, cookie

    def new(self) -> tuple[str, Session]:
        """A fresh session and its token (the cookie's value)."""
        with self.lock:
            while len(self.by_token) >= MAX_SESSIONS:  # forget the oldest browser
                self.by_token.pop(next(iter(self.by_token)))
            token = secrets.token_urlsafe(18)
            self.by_token[token] = self._session()
            return token, self.by_token[token]
