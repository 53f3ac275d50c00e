"""The tour app: its HTTP API on a real server, and one question driven in headless Chromium."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import pytest

from tests.browser import SCREENSHOTS, headless_page
from tests.explain.conftest import QUESTION


def post(url, body):
    request = urllib.request.Request(
        url, data=json.dumps(body).encode(), headers={"Content-Type": "application/json"}
    )
    try:
        with urllib.request.urlopen(request, timeout=60) as answer:
            return answer.status, json.loads(answer.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_generate_ask_accept_and_ask_again(app):
    """Generate a tour, ask why, accept the counterfactual, and ask about the new tour."""
    status, state = post(f"{app}/api/generate", {})
    assert status == 200 and len(state["route"]["stops"]) == 10
    status, answer = post(f"{app}/api/ask", {"question": QUESTION})
    assert status == 200 and answer["missed"] == ["Kyoto Geishinkan"]
    assert "Kyoto Geishinkan" in answer["text"] and answer["explained_step"] == 2
    assert answer["counterfactual"]["stops"][2] == "Kiyomizu-dera Temple"
    status, accepted = post(f"{app}/api/accept", {})
    assert status == 200 and accepted["dropped"] == ["Kyoto Geishinkan"]
    included = [d["name"] for d in accepted["destinations"] if d["included"]]
    assert "Kyoto Geishinkan" not in included
    assert accepted["route"]["stops"][2] == "Kiyomizu-dera Temple"
    # the accepted route can be questioned in turn
    status, again = post(
        f"{app}/api/ask", {"question": "Why Nijo-jo Castle after Kiyomizu-dera instead of Ryoanji?"}
    )
    assert status == 200 and again["explained_step"] == 3


def test_an_app_given_a_classifier_labels_the_intentions_with_it():
    """``serve(classifier=...)``: the answer's intentions come from the shipped classifier,
    which reads the tour's longitude and latitude rescaled, and says so."""
    pytest.importorskip("torch")
    from rex.model import load_classifier
    from tests.explain.conftest import running_app

    with running_app(classifier=load_classifier("tsptw20")) as (_, url):
        post(f"{url}/api/generate", {})
        status, answer = post(f"{url}/api/ask", {"question": QUESTION})
    assert status == 200 and "intentions from the classifier" in answer["text"]
    assert "trained on coordinates in the unit square" in answer["text"]
    assert answer["missed"] == ["Kyoto Geishinkan"]


def test_rex_app_refuses_an_unknown_classifier_before_serving(capsys):
    """``rex app --classifier nosuch``: exit 2 naming the shipped ones, no server started."""
    from rex.cli import main

    assert main(["app", "--port", "0", "--classifier", "nosuch"]) == 2
    assert "no shipped classifier 'nosuch/ec_ce'" in capsys.readouterr().err


def test_bad_requests_answer_400_with_the_reason(app):
    """Requests out of order or naming unknown destinations get 400 with the reason."""
    status, answer = post(f"{app}/api/ask", {"question": QUESTION})
    assert status == 400 and "generate a route first" in answer["error"]
    status, answer = post(f"{app}/api/generate", {"include": ["Tokyo Tower"]})
    assert status == 400 and "unknown destinations ['Tokyo Tower']" in answer["error"]
    status, answer = post(f"{app}/api/accept", {})
    assert status == 400 and "ask a question first" in answer["error"]


def test_window_edits_change_the_route(app):
    """Dinner at Hanamikoji moved to 17:00-18:00 reorders the day; lunch there cannot fit."""
    _, before = post(f"{app}/api/generate", {})
    _, after = post(f"{app}/api/generate", {"windows": {"Hanamikoji Dori": ["17:00", "18:00"]}})
    assert before["route"]["stops"].index("Hanamikoji Dori") == 8
    k = after["route"]["stops"].index("Hanamikoji Dori")
    assert after["route"]["stops"] != before["route"]["stops"]
    assert "17:00" <= after["route"]["starts"][k] <= "18:00"
    status, answer = post(
        f"{app}/api/generate", {"windows": {"Hanamikoji Dori": ["12:00", "13:00"]}}
    )
    assert status == 400 and "meets every opening time" in answer["error"]


@pytest.mark.slow
def test_one_question_in_headless_chromium(app):
    """Generate, ask in the chat box, see the answer and both routes; keep a screenshot."""
    with headless_page(1400, 900) as page:
        page.goto(app)
        page.click("#generate")
        page.wait_for_selector("#itinerary li")
        page.fill("#question", QUESTION)
        page.click("#ask")
        # the answer's map, not the example question the route message offers, says it came
        page.wait_for_selector("#cf line.edge")
        page.wait_for_function("document.getElementById('chat').textContent.includes('Geishinkan')")
        assert page.locator("#cf line.edge").count() == 8  # the counterfactual route's edges
        assert page.locator("#actual line.edge[data-step='2']").get_attribute("stroke") == "#d62728"
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        shot = SCREENSHOTS / "app-kyoto-question.png"
        page.screenshot(path=str(shot), full_page=True)
        page.click("#accept")
        page.wait_for_function(
            "document.getElementById('actual-title').textContent === 'Current route'"
        )
    assert shot.stat().st_size > 10_000
