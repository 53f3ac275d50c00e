"""Explanation text from an LLM behind any OpenAI-compatible chat endpoint, with a safe fallback.

The prompt is built from the structured comparison (JSON of the values and
their differences), never from free text alone: a role, the terminology, one
worked example, and instructions. Temperature 0. On a timeout, an HTTP
error, a refused or malformed answer, the template text is returned with a
visible notice saying why.

Configuration: arguments, else ``REX_LLM_BASE_URL`` / ``OPENAI_BASE_URL``,
``REX_LLM_MODEL`` / ``OPENAI_MODEL``, ``OPENAI_API_KEY`` and ``REX_LLM_TIMEOUT`` (seconds
for a whole answer, retries included; 20 by default).
"""

from __future__ import annotations

import http.client
import json
import os
import re
import threading
import time
import urllib.error
import urllib.request
from dataclasses import asdict, dataclass

from rex.errors import RexError
from rex.explain.explanation import Explanation
from rex.explain.text import Units, template_text

ROLE = (
    "You are RouteExplainer. You justify the edge a routing solver chose (the actual edge) to "
    "the person who asked why the route does not take another edge (the counterfactual edge)."
)
TERMS = (
    "Terms: a node is a stop; an edge goes from one stop to the next; the step is the edge's "
    "position in the route; an edge's intention is why it is there (route_length: it keeps the "
    "route short; time_window: it keeps a time window; prize_penalty: it collects prize or avoids "
    "penalties; capacity: the vehicle's load forces it). The counterfactual route takes the "
    "counterfactual edge and then the best completion a solver finds."
)
EXAMPLE_INPUT = {
    "question": "Why C after B (step 2), and not D?",
    "actual": {"edge": ["B", "C"], "intention": "time_window", "total_travel": "1 h 40 min",
               "missed": []},
    "counterfactual": {"edge": ["B", "D"], "intention": "route_length",
                       "total_travel": "1 h 25 min", "missed": ["E (window 10:00-10:30)"]},
    "differences": {"extra_length_if_cf": "-15 min", "newly_missed_if_cf": ["E"]},
}  # fmt: skip
EXAMPLE_ANSWER = (
    "### Actual edge B -> C\nPros: every stop is reached in its window. Cons: 15 min more "
    "travel.\n### Counterfactual edge B -> D\nPros: 15 min less travel. Cons: E can no longer be "
    "reached before 10:30, because going to D first delays everything after it.\n### Summary\n"
    "Keep B -> C: the saving of D costs the visit to E."
)
INSTRUCTIONS = (
    "Answer in Markdown with the three parts of the example. Use only the facts in the input. "
    "Reason causally (a shorter route that skips stops is shorter because it skips them). Name "
    "every stop the counterfactual misses. If the counterfactual is better, say so; do not force "
    "a justification. Keep it under 200 words."
)


@dataclass(frozen=True)
class LLMConfig:
    """Where and how to ask: base URL (``.../v1``), model, key, timeout, retries."""

    base_url: str | None = None
    model: str | None = None
    api_key: str | None = None
    timeout: float | None = None  # seconds for a whole answer; REX_LLM_TIMEOUT, else 20
    retries: int = 1

    def resolved(self) -> LLMConfig:
        """Fill unset fields from the environment."""
        env = os.environ
        timeout = self.timeout
        if timeout is None:
            given = env.get("REX_LLM_TIMEOUT", "20")
            try:
                timeout = float(given)
            except ValueError:
                timeout = None
            if timeout is None or not 0 < timeout < float("inf"):
                raise RexError(f"REX_LLM_TIMEOUT={given!r}: expected a number of seconds above 0")
        return LLMConfig(
            base_url=self.base_url or env.get("REX_LLM_BASE_URL") or env.get("OPENAI_BASE_URL"),
            model=self.model or env.get("REX_LLM_MODEL") or env.get("OPENAI_MODEL"),
            api_key=self.api_key or env.get("OPENAI_API_KEY"),
            timeout=timeout,
            retries=self.retries,
        )


@dataclass(frozen=True)
class WrittenText:
    """The explanation text and who wrote it (``llm`` or ``template``), with a notice on fallback."""

    text: str
    writer: str
    notice: str | None = None


def structured_input(explanation: Explanation, units: Units) -> dict:
    """The facts the LLM may use: the question, both routes' values, the signed differences."""
    e = explanation

    def side(values, edge):
        intention = values.intentions[e.question.vehicle][e.question.step - 1]
        missed = sorted(set(values.missed_windows) | set(values.skipped))
        return {
            "edge": [e.name(v) for v in edge],
            "intention": intention.intention,
            "total_travel": units.duration(values.long_term_length),
            "objective": values.objective,
            "feasibility_ratio": round(values.feasibility_ratio, 3),
            "later_intentions": {k: round(v, 3) for k, v in values.class_ratio.items()},
            "missed": [e.name(v) for v in missed],
        }

    differences = {k: v for k, v in asdict(e.comparison).items() if v not in (None, (), {})}
    differences["newly_missed_if_cf"] = [e.name(v) for v in e.comparison.newly_missed_if_cf]
    tail, head = e.actual.edge
    return {
        "question": f"Why {e.name(head)} after {e.name(tail)} (step {e.question.step}), "
        f"and not {e.name(e.cf.edge[1])}?",
        "actual": side(e.actual, e.actual.edge),
        "counterfactual": side(e.cf, e.cf.edge),
        "differences": differences,
        "remarks": {
            e.name(v): units.remarks[v] for v in range(len(units.remarks or ())) if units.remarks[v]
        },
    }


def messages(explanation: Explanation, units: Units) -> list[dict]:
    """The chat messages of the prompt."""
    return [
        {"role": "system", "content": f"{ROLE}\n{TERMS}\n{INSTRUCTIONS}"},
        {"role": "user", "content": json.dumps(EXAMPLE_INPUT)},
        {"role": "assistant", "content": EXAMPLE_ANSWER},
        {"role": "user", "content": json.dumps(structured_input(explanation, units), default=str)},
    ]


class LLMError(RuntimeError):
    """The endpoint did not give a usable answer."""


def _deadline(config: LLMConfig, deadline: float | None) -> float:
    """The monotonic time by which the whole answer is due (retries included)."""
    return time.monotonic() + config.timeout if deadline is None else deadline


def answer_deadline(config: LLMConfig | None = None) -> float:
    """The one deadline (monotonic) of an answer that reads the question and writes the
    text with the LLM: pass it to :func:`llm_question` and :func:`llm_text` both."""
    return _deadline((config or LLMConfig()).resolved(), None)


def _ask(config: LLMConfig, chat: list[dict], deadline: float | None = None) -> str:
    """The endpoint's answer by ``deadline`` (monotonic; default ``config.timeout`` from now).

    The deadline holds for the whole answer, not per read: a server that trickles
    bytes would keep a per-read timeout alive for ever, so the request runs in a
    daemon thread and is abandoned at the deadline.
    """
    outcome: dict = {}
    left = _deadline(config, deadline) - time.monotonic()
    if left <= 0:
        raise LLMError(f"no answer from {config.base_url} within {config.timeout:g} s")

    def run() -> None:
        try:
            outcome["text"] = _request(config, chat, left)
        except LLMError as exc:
            outcome["error"] = exc
        except Exception as exc:
            outcome["error"] = LLMError(f"no usable answer from {config.base_url}: {exc!r}")

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(left)
    if worker.is_alive():
        raise LLMError(f"no answer from {config.base_url} within {config.timeout:g} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["text"]


def _request(config: LLMConfig, chat: list[dict], timeout: float) -> str:
    body = json.dumps({"model": config.model, "messages": chat, "temperature": 0}).encode()
    request = urllib.request.Request(
        config.base_url.rstrip("/") + "/chat/completions",
        data=body,
        headers={
            "Content-Type": "application/json",
            **({"Authorization": f"Bearer {config.api_key}"} if config.api_key else {}),
        },
    )
    try:
        with urllib.request.urlopen(request, timeout=timeout) as answer:
            payload = json.loads(answer.read())
    except urllib.error.HTTPError as exc:
        raise LLMError(f"HTTP {exc.code} from {config.base_url}") from None
    except (urllib.error.URLError, TimeoutError, OSError, http.client.HTTPException) as exc:
        raise LLMError(f"no answer from {config.base_url}: {exc!r}") from None
    except ValueError:
        raise LLMError("the endpoint's answer is not JSON") from None
    try:
        text = payload["choices"][0]["message"]["content"]
    except (KeyError, IndexError, TypeError):
        raise LLMError("the answer has no choices[0].message.content") from None
    if not isinstance(text, str) or not text.strip():
        raise LLMError("the answer is empty")
    return text


def llm_text(
    explanation: Explanation,
    units: Units | None = None,
    config: LLMConfig | None = None,
    deadline: float | None = None,
) -> WrittenText:
    """The LLM's explanation, or the template's with a notice when the LLM cannot give one.

    Parameters
    ----------
    explanation, units
        What to explain, and how numbers are shown.
    config
        The endpoint (unset fields from the environment).
    deadline
        Monotonic time by which the text is due, retries included; default
        ``config.timeout`` seconds from now. A caller that also reads the question with
        the LLM passes one deadline to both.
    """
    units = units or Units()
    config = (config or LLMConfig()).resolved()
    fallback = template_text(explanation, units)
    if not config.base_url or not config.model:
        notice = "no LLM configured (set REX_LLM_BASE_URL and REX_LLM_MODEL): template text"
        return WrittenText(fallback, "template", notice)
    chat = messages(explanation, units)
    deadline = _deadline(config, deadline)
    reason = ""
    for attempt in range(config.retries + 1):
        try:
            text = _ask(config, chat, deadline)
        except LLMError as exc:
            reason = str(exc)
            pause = 0.2 * (attempt + 1)
            if time.monotonic() + pause >= deadline:
                break  # no time left for another try: the notice's deadline is the real one
            time.sleep(pause)
            continue
        wrong = check_text(text, explanation)
        if wrong is None:
            return WrittenText(text, "llm")
        return WrittenText(fallback, "template", f"LLM answer rejected ({wrong}): template text")
    return WrittenText(fallback, "template", f"LLM unavailable ({reason}): template text")


def check_text(text: str, explanation: Explanation) -> str | None:
    """Why an LLM answer does not fit the structured explanation (None when it fits).

    It must name the stop the route actually goes to and the asked
    alternative, and any step it names must be the asked step; an answer
    about another question, or another edge of the route, is refused.
    """
    from rex.explain.questions import normalise

    e = explanation
    plain = f" {normalise(text)} "
    if e.names:
        for role, node in (("actual next stop", e.actual.edge[1]), ("alternative", e.cf.edge[1])):
            if node != 0 and f" {normalise(e.name(node))} " not in plain:
                return f"it does not name the {role} {e.name(node)!r}"
    steps = {int(n) for n in re.findall(r"\bsteps?\s+(\d+)", text, flags=re.IGNORECASE)}
    if steps - {e.question.step}:
        return f"it speaks of step {sorted(steps - {e.question.step})[0]}, the question is step {e.question.step}"
    return swapped_roles(text, explanation) if e.names else None


def swapped_roles(text: str, explanation: Explanation) -> str | None:
    """Why ``text`` gives the asked stops each other's roles (None when it does not).

    Naming both stops is not enough: "the route goes to <alternative> after <previous>,
    not to <next stop>" names them and says the opposite of the route. Each sentence is
    read with the stops' names replaced by their roles, and the claims that fix a role
    are checked: "X after <previous>", "after <previous> it goes to X", "the route goes
    to X ..., not (to) Y" and "why not (go to) X". Hypotheticals ("going to X instead of
    Y saves ...") fix no role and pass.
    """
    from rex.explain.questions import normalise

    e = explanation
    previous, actual, alternative = e.actual.edge[0], e.actual.edge[1], e.cf.edge[1]
    names = sorted(range(len(e.names)), key=lambda v: -len(normalise(e.names[v])))
    role = {previous: "prevstop", actual: "nextstop", alternative: "altstop"}
    go = r"(?:goes|heads|continues|moves|visits|travels|proceeds)(?: on)?(?: to)?"
    claims = [
        (r"\baltstop after prevstop\b", "next"),
        (rf"\bafter prevstop(?: the route| it| we)? {go} altstop\b", "next"),
        (
            rf"\b(?:route|it|we) (?:\w+ ){{0,2}}{go} altstop\b.*\bnot(?: to| going to)? nextstop\b",
            "next",
        ),
        (r"\bwhy not(?: go to| visit| going to)? nextstop\b", "alternative"),
    ]
    for sentence in re.split(r"[.!?;\n]+", text):
        plain = f" {normalise(sentence)} "
        for v in names:
            plain = plain.replace(f" {normalise(e.names[v])} ", f" {role.get(v, 'otherstop')} ")
        for pattern, claimed in claims:
            if re.search(pattern, plain):
                if claimed == "next":
                    return (
                        f"it says the route goes to {e.name(alternative)} after "
                        f"{e.name(previous)}; it goes to {e.name(actual)}"
                    )
                return (
                    f"it calls {e.name(actual)} the alternative; the alternative is "
                    f"{e.name(alternative)}"
                )
    return None


QUESTION_PROMPT = (
    "Extract a why-not question about a route. Stops are named in the list given. Answer with "
    'JSON only: {"previous": name, "actual": name or null, "alternative": name}: the stop the '
    "edge leaves, the stop the route goes to next, the stop the person would go to instead. "
    'If the question is not of that kind, answer {"error": "what is missing"}.'
)


def llm_question(
    text: str,
    route,
    names,
    config: LLMConfig | None = None,
    vehicle: int = 0,
    deadline: float | None = None,
):
    """Read a free-form why-not question with the LLM; its JSON answer is validated.

    The names it returns go through the same robust matching as typed names,
    and the edge must exist in ``route``. Raises ``QuestionError`` when the
    answer is not usable; falls back to the pattern parser when no LLM
    answers at all (by ``deadline``, monotonic; default ``config.timeout`` from now).
    """
    from rex.counterfactual import QuestionError
    from rex.explain.questions import match_name, normalise, parse_question

    config = (config or LLMConfig()).resolved()
    if not config.base_url or not config.model:
        return parse_question(text, route, names, vehicle)
    try:  # what was typed, read literally, wins over any reading of it
        return parse_question(text, route, names, vehicle)
    except QuestionError:
        pass
    stops = ", ".join(names[v] for v in route)
    chat = [
        {"role": "system", "content": QUESTION_PROMPT},
        {
            "role": "user",
            "content": json.dumps({"stops": list(names), "route": stops, "question": text}),
        },
    ]
    try:
        answer = _ask(config, chat, deadline)
    except LLMError:
        return parse_question(text, route, names, vehicle)
    try:
        data = json.loads(answer.strip().removeprefix("```json").removesuffix("```"))
    except ValueError:
        raise QuestionError(
            f"the LLM's reading of the question is not JSON: {answer[:80]!r}"
        ) from None
    if not isinstance(data, dict) or "error" in data:
        reason = data.get("error") if isinstance(data, dict) else data
        raise QuestionError(f"the question could not be read: {reason}")
    if not isinstance(data.get("previous"), str) or not isinstance(data.get("alternative"), str):
        raise QuestionError(f"the LLM's reading lacks 'previous' or 'alternative': {data}")
    previous = match_name(data["previous"], names)
    alternative = match_name(data["alternative"], names)
    plain = f" {normalise(text)} "
    for node in (previous, alternative):
        words = [w for w in normalise(names[node]).split() if len(w) > 3] or normalise(
            names[node]
        ).split()
        if not any(f" {w} " in plain for w in words):
            raise QuestionError(
                f"the LLM read the question as about {names[node]!r}, which it does not mention"
            )
    actual = data.get("actual")
    if actual:
        actual = names[match_name(actual, names)]
        return parse_question(
            f"Why {actual} after {names[previous]} instead of {names[alternative]}?",
            route,
            names,
            vehicle,
        )
    return parse_question(
        f"Why not {names[alternative]} after {names[previous]}?", route, names, vehicle
    )
