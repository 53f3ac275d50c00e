"""The LLM writer against a fake OpenAI-compatible server on 127.0.0.1 (fallback on every failure)."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import ClassVar

import pytest

from rex.counterfactual import QuestionError, WhyNotQuestion
from rex.explain.explanation import explain
from rex.explain.kyoto import kyoto_tour
from rex.explain.llm import LLMConfig, llm_text
from rex.explain.text import Units
from rex.solvers import OrToolsSolver

GOOD_ANSWER = (
    "### Summary\nGoing to Ginkaku-ji Temple at step 2 instead of Kiyomizu-dera Temple keeps "
    "Kyoto Geishinkan in the day."
)


class FakeChat(BaseHTTPRequestHandler):
    """Speaks /v1/chat/completions; ``mode`` picks the behaviour."""

    mode = "ok"
    content = None  # the answer's text (default: an explanation)
    requests: ClassVar[list] = []

    def log_message(self, *args):
        pass

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        FakeChat.requests.append((self.path, self.headers.get("Authorization"), body))
        if FakeChat.mode == "500":
            self.send_response(500)
            self.end_headers()
            return
        if FakeChat.mode == "slow":
            time.sleep(2.0)
        if FakeChat.mode == "trickle":  # one byte at a time: per-read timeouts never fire
            self.send_response(200)
            self.send_header("Content-Length", "1000")
            self.end_headers()
            for _ in range(40):
                self.wfile.write(b" ")
                self.wfile.flush()
                time.sleep(0.1)
            return
        payload = (
            b"{not json"
            if FakeChat.mode == "malformed"
            else json.dumps(
                {
                    "choices": [
                        {
                            "message": {
                                "role": "assistant",
                                "content": FakeChat.content or GOOD_ANSWER,
                            }
                        }
                    ]
                }
            ).encode()
        )
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)


@pytest.fixture(scope="module")
def server():
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), FakeChat)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/v1"
    httpd.shutdown()


@pytest.fixture(scope="module")
def kyoto():
    tour = kyoto_tour()
    solver = OrToolsSolver(time_limit=None, solution_limit=200)
    actual = solver.solve(tour.instance)
    e = explain(tour.instance, actual, WhyNotQuestion(0, 2, 4), solver=solver, names=tour.names)
    return e, Units(tour.clock, tour.remarks)


def written_for(server, kyoto, content: str):
    """What ``llm_text`` makes of an endpoint that answers ``content``."""
    FakeChat.mode, FakeChat.content = "ok", content
    try:
        return llm_text(*kyoto, config(server))
    finally:
        FakeChat.content = None


def config(url, **kw):
    return LLMConfig(
        base_url=url, model="fake-model", api_key="sk-test", timeout=1.0, retries=0, **kw
    )


def test_normal_answer_is_used_and_the_prompt_is_structured(server, kyoto):
    """The endpoint's answer is used, and the request carries the model, key and facts as JSON."""
    FakeChat.mode, FakeChat.requests = "ok", []
    written = llm_text(*kyoto, config(server))
    assert written.writer == "llm" and written.text.startswith("### Summary")
    path, auth, body = FakeChat.requests[-1]
    assert path == "/v1/chat/completions" and auth == "Bearer sk-test"
    assert body["temperature"] == 0 and body["model"] == "fake-model"
    facts = json.loads(body["messages"][-1]["content"])
    assert facts["differences"]["newly_missed_if_cf"] == ["Kyoto Geishinkan"]
    assert [m["role"] for m in body["messages"]] == ["system", "user", "assistant", "user"]


@pytest.mark.parametrize(
    ("mode", "reason"), [("malformed", "not JSON"), ("500", "HTTP 500"), ("slow", "no answer")]
)
def test_failures_fall_back_to_the_template_with_a_notice(server, kyoto, mode, reason):
    """A malformed, failing or silent endpoint gives the template text, with a notice saying why."""
    FakeChat.mode = mode
    written = llm_text(*kyoto, config(server))
    assert written.writer == "template"
    assert reason in written.notice and "template text" in written.notice
    assert "Kyoto Geishinkan" in written.text


def test_no_endpoint_configured_says_so(kyoto, monkeypatch):
    """Without an endpoint the template text is used and the notice says no LLM is configured."""
    for name in ("REX_LLM_BASE_URL", "OPENAI_BASE_URL", "REX_LLM_MODEL", "OPENAI_MODEL"):
        monkeypatch.delenv(name, raising=False)
    written = llm_text(*kyoto, LLMConfig())
    assert written.writer == "template" and "no LLM configured" in written.notice


def test_the_environment_configures_the_endpoint(server, kyoto, monkeypatch):
    """REX_LLM_BASE_URL and REX_LLM_MODEL pick the endpoint and the model."""
    FakeChat.mode = "ok"
    monkeypatch.setenv("REX_LLM_BASE_URL", server)
    monkeypatch.setenv("REX_LLM_MODEL", "env-model")
    assert llm_text(*kyoto, LLMConfig(timeout=1.0, retries=0)).writer == "llm"
    assert FakeChat.requests[-1][2]["model"] == "env-model"


ROUTE = (0, 3, 2, 6, 5, 7, 1, 4, 8, 0)


def test_llm_reads_a_free_form_question_and_its_json_is_validated(server):
    """A free-form question becomes stops of the tour; unknown names and non-JSON are refused."""
    from rex.explain.llm import llm_question

    names = kyoto_tour().names
    FakeChat.mode = "ok"
    FakeChat.content = json.dumps(
        {"previous": "Fushimi Inari", "actual": "Ginkakuji", "alternative": "Kiyomizu dera"}
    )
    try:
        question = llm_question(
            "I'd rather see Kiyomizu right after the shrine, why not?", ROUTE, names, config(server)
        )
        assert (question.step, question.alternative) == (2, 4)
        FakeChat.content = json.dumps({"previous": "Fushimi", "alternative": "Tokyo Tower"})
        with pytest.raises(QuestionError, match="no destination called 'Tokyo Tower'"):
            llm_question("why not Tokyo Tower?", ROUTE, names, config(server))
        FakeChat.content = "Sure! The step is 2."
        with pytest.raises(QuestionError, match="not JSON"):
            llm_question("why not Kiyomizu?", ROUTE, names, config(server))
        FakeChat.content = json.dumps({"error": "no alternative stop named"})
        with pytest.raises(QuestionError, match="no alternative stop named"):
            llm_question("is this good?", ROUTE, names, config(server))
    finally:
        FakeChat.content = None


def test_llm_question_falls_back_to_the_pattern_parser_when_the_endpoint_fails(server):
    """A failing endpoint leaves the question to the pattern parser."""
    from rex.explain.llm import llm_question

    FakeChat.mode = "500"
    question = llm_question(
        "Why not Kiyomizu-dera after Fushimi Inari?", ROUTE, kyoto_tour().names, config(server)
    )
    assert (question.step, question.alternative) == (2, 4)


def test_a_trickling_endpoint_is_cut_off_at_one_overall_deadline(server, kyoto):
    """An endpoint that trickles bytes is cut off at one deadline for the whole answer."""
    FakeChat.mode = "trickle"
    started = time.monotonic()
    written = llm_text(*kyoto, config(server))
    assert time.monotonic() - started < 3.0  # timeout 1 s in all, not per byte
    assert written.writer == "template" and "within 1 s" in written.notice
    FakeChat.mode = "ok"


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("### Summary\nRyoanji Temple first is better.", "does not name the actual next stop"),
        (
            "### Summary\nAt step 1, Ginkaku-ji Temple beats Kiyomizu-dera Temple.",
            "speaks of step 1",
        ),
    ],
)
def test_an_answer_about_another_question_is_rejected(server, kyoto, content, reason):
    """An answer about another stop or step is rejected for the template text."""
    written = written_for(server, kyoto, content)
    assert written.writer == "template" and reason in written.notice
    assert "Kyoto Geishinkan" in written.text


def test_a_rewritten_question_does_not_replace_what_was_typed(server):
    """The endpoint claims step 1 / Ryoanji; the typed question (step 2 / Kiyomizu) wins."""
    from rex.explain.llm import llm_question

    FakeChat.mode = "ok"
    FakeChat.content = json.dumps(
        {"previous": "Kyoto Station", "actual": "Nijo-jo Castle", "alternative": "Ryoanji Temple"}
    )
    try:
        names = kyoto_tour().names
        question = llm_question(
            "Why Ginkaku-ji after Fushimi Inari instead of Kiyomizu-dera?",
            ROUTE,
            names,
            config(server),
        )
        assert (question.step, question.alternative) == (2, 4)
        with pytest.raises(QuestionError, match="does not mention"):
            llm_question("I'd rather see the shrine later, why not?", ROUTE, names, config(server))
    finally:
        FakeChat.content = None


SWAPPED = (
    "### Summary\nThe route goes to Kiyomizu-dera Temple after Fushimi Inari-taisha Shrine, "
    "not to Ginkaku-ji Temple."
)


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (SWAPPED, "says the route goes to Kiyomizu-dera Temple after Fushimi Inari-taisha Shrine"),
        (
            "After Fushimi Inari-taisha Shrine the route heads to Kiyomizu-dera Temple; "
            "Ginkaku-ji Temple waits.",
            "says the route goes to Kiyomizu-dera Temple",
        ),
        (
            "### Summary\nWhy not Ginkaku-ji Temple? Because Kiyomizu-dera Temple is better.",
            "calls Ginkaku-ji Temple the alternative",
        ),
    ],
)
def test_an_answer_that_swaps_the_asked_stops_is_rejected(server, kyoto, content, reason):
    """Both names present, roles swapped: refused, with the roles the route really has."""
    written = written_for(server, kyoto, content)
    assert written.writer == "template" and reason in written.notice


def test_a_hypothetical_naming_both_stops_is_accepted(server, kyoto):
    """'Going to X instead of Y' fixes no role: the good answer's wording passes."""
    written = written_for(
        server,
        kyoto,
        "### Summary\nThe route goes to Ginkaku-ji Temple after Fushimi Inari-taisha Shrine. "
        "Going to Kiyomizu-dera Temple instead of Ginkaku-ji Temple would miss Kyoto Geishinkan.",
    )
    assert written.writer == "llm", written.notice


def test_retries_share_one_deadline_and_the_notice_says_it(server, kyoto):
    """A trickling endpoint with a retry: cut off at the one deadline, not per attempt."""
    FakeChat.mode = "trickle"
    started = time.monotonic()
    try:
        written = llm_text(*kyoto, LLMConfig(base_url=server, model="m", timeout=1.0, retries=2))
    finally:
        FakeChat.mode = "ok"
    assert time.monotonic() - started < 1.6  # three attempts allowed, one second in all
    assert written.writer == "template" and "within 1 s" in written.notice


def test_the_question_and_the_text_share_one_deadline(server, monkeypatch):
    """The app reads the question and writes the text with the LLM: one deadline for both."""
    from rex.explain.sessions import Session

    monkeypatch.setenv("REX_LLM_BASE_URL", server)
    monkeypatch.setenv("REX_LLM_MODEL", "fake-model")
    monkeypatch.setenv("REX_LLM_TIMEOUT", "1")
    session = Session(kyoto_tour(), use_llm=True)
    session.run(session.generate, None, None)
    FakeChat.mode = "trickle"
    started = time.monotonic()
    try:
        answer = session.answer("I wonder about the shrine, why that way?")
    except QuestionError:
        answer = None  # the question could not be read by the deadline: refused, in time
    finally:
        FakeChat.mode = "ok"
    assert time.monotonic() - started < 2.5  # one second of LLM, plus the solves
    if answer is not None:
        assert "within 1 s" in answer["notice"]


@pytest.mark.parametrize("given", ["soon", "0", "-3", "inf"])
def test_a_bad_llm_timeout_is_named(monkeypatch, given):
    """A REX_LLM_TIMEOUT that is not a positive finite number is refused by value."""
    from rex.errors import RexError

    monkeypatch.setenv("REX_LLM_TIMEOUT", given)
    with pytest.raises(RexError, match=f"REX_LLM_TIMEOUT='{given}'"):
        LLMConfig().resolved()
