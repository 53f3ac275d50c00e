"""The app under hostile but fair use: bad bodies, foreign pages, bursts, several browsers."""

from __future__ import annotations

import http.client
import json
from concurrent.futures import ThreadPoolExecutor

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rex.explain.app import MAX_BODY
from rex.explain.kyoto import kyoto_tour
from tests.explain.conftest import QUESTION
from tests.fuzzing import fuzz_settings


def request(port, method, path, body=None, headers=None, raw=None):
    """(status, JSON answer, response headers) of one request; the connection must answer."""
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    payload = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    sent = {"Content-Type": "application/json", **(headers or {})}
    connection.request(method, path, body=payload, headers=sent)
    answer = connection.getresponse()
    data = answer.read()
    connection.close()
    is_json = answer.getheader("Content-Type", "").startswith("application/json")
    return answer.status, json.loads(data) if is_json else data, answer.headers  # any case


def test_a_failed_generate_changes_nothing(port):
    """A refused /api/generate leaves the session's route as it was."""
    _, good, _ = request(port, "POST", "/api/generate", {})
    status, bad, _ = request(
        port, "POST", "/api/generate", {"windows": {"Kinkaku-ji Temple": ["15:00", "10:00"]}}
    )
    assert status == 400 and "opens at 15:00, after it closes at 10:00" in bad["error"]
    status, state, _ = request(port, "GET", "/api/state")
    assert status == 200 and state == good
    status, again, _ = request(port, "POST", "/api/generate", {})
    assert status == 200 and again["route"] == good["route"]


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (b"[1, 2]", "expected a JSON object, got list"),
        (b'"hello"', "expected a JSON object, got str"),
        (b"{not json", "not valid JSON"),
        (b'{"windows": ["a"]}', "windows must map destination names"),
        (b'{"include": "Kinkaku-ji Temple"}', "include must be a list"),
        (b'{"windows": {"Kinkaku-ji Temple": ["4pm", "18:00"]}}', "'4pm' is not a clock time"),
        (b'{"windows": {"Kinkaku-ji Temple": ["25:99", "26:00"]}}', "'25:99' is not a clock time"),
    ],
)
def test_malformed_bodies_get_400_with_the_reason(port, raw, message):
    """Malformed JSON bodies get 400 with what was expected, and the app goes on serving."""
    status, answer, _ = request(port, "POST", "/api/generate", raw=raw)
    assert status == 400 and message in answer["error"]
    assert request(port, "GET", "/api/state")[0] == 200  # the app still serves


def test_foreign_pages_and_hosts_are_refused(port):
    """Requests from a foreign origin or host get 403, and a non-JSON content type 415."""
    status, answer, _ = request(
        port, "POST", "/api/generate", {}, headers={"Origin": "http://evil.example"}
    )
    assert status == 403 and "evil.example" in answer["error"]
    status, _, _ = request(
        port, "POST", "/api/generate", {}, headers={"Content-Type": "text/plain"}
    )
    assert status == 415
    status, answer, _ = request(port, "GET", "/api/state", headers={"Host": f"evil.example:{port}"})
    assert status == 403 and "is not served" in answer["error"]
    own = {"Origin": f"http://127.0.0.1:{port}"}
    assert request(port, "POST", "/api/generate", {}, headers=own)[0] == 200


def test_an_oversized_body_is_refused_unread(port):
    """A body over the size limit gets 413 naming the limit."""
    status, answer, _ = request(port, "POST", "/api/ask", raw=b" " * (MAX_BODY + 1))
    assert status == 413 and str(MAX_BODY) in answer["error"]


def test_fifty_concurrent_questions_are_all_answered(port):
    """Fifty questions at once are all answered, each with the same answer."""
    assert request(port, "POST", "/api/generate", {})[0] == 200
    with ThreadPoolExecutor(max_workers=50) as pool:
        answers = list(
            pool.map(lambda _: request(port, "POST", "/api/ask", {"question": QUESTION}), range(50))
        )
    assert all(status == 200 for status, _, _ in answers)
    assert {a["missed"][0] for _, a, _ in answers} == {"Kyoto Geishinkan"}


def cookie_of(port) -> str:
    _, _, headers = request(port, "GET", "/", raw=None)
    return headers["Set-Cookie"].split(";")[0]


def test_two_browsers_do_not_see_each_other(port):
    """Two sessions keep separate routes: one's tour is not the other's."""
    first, second = {"Cookie": cookie_of(port)}, {"Cookie": cookie_of(port)}
    assert first != second
    assert request(port, "POST", "/api/generate", {}, headers=first)[0] == 200
    assert request(port, "POST", "/api/ask", {"question": QUESTION}, headers=first)[0] == 200
    status, answer, _ = request(port, "POST", "/api/ask", {"question": QUESTION}, headers=second)
    assert status == 400 and "generate a route first" in answer["error"]
    assert request(port, "GET", "/api/state", headers=second)[1]["route"] is None
    assert request(port, "POST", "/api/accept", {}, headers=first)[0] == 200


def test_a_destination_left_out_is_named_as_not_in_the_tour(port):
    """Asking about a destination left out of the tour says it is not in the tour."""
    _, state, _ = request(port, "GET", "/api/state")
    names = [d["name"] for d in state["destinations"][1:] if d["name"] != "Ryoanji Temple"]
    assert request(port, "POST", "/api/generate", {"include": names})[0] == 200
    status, answer, _ = request(
        port,
        "POST",
        "/api/ask",
        {"question": "Why Nijo-jo Castle after Kinkaku-ji instead of Ryoanji Temple?"},
    )
    assert status == 400 and "Ryoanji Temple is not in the tour" in answer["error"]


def test_an_unreachable_window_is_explained_in_clock_times(port):
    """A window that cannot be met is explained in the tour's words, not the solver's."""
    status, answer, _ = request(
        port, "POST", "/api/generate", {"windows": {"Kinkaku-ji Temple": ["07:00", "07:05"]}}
    )
    assert (
        status == 400 and "Kinkaku-ji Temple cannot be reached before it closes" in answer["error"]
    )
    assert "infeasible prefix" not in answer["error"]


@pytest.mark.slow  # it waits out a hanging endpoint
def test_a_slow_llm_does_not_freeze_the_page(monkeypatch):
    """While a question waits for a hanging LLM endpoint, the state still answers at once."""
    import threading
    import time
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    class Hanging(BaseHTTPRequestHandler):
        def log_message(self, *args):
            pass

        def do_POST(self):
            time.sleep(4)
            self.send_response(500)
            self.end_headers()

    llm = ThreadingHTTPServer(("127.0.0.1", 0), Hanging)
    threading.Thread(target=llm.serve_forever, daemon=True).start()
    monkeypatch.setenv("REX_LLM_BASE_URL", f"http://127.0.0.1:{llm.server_address[1]}/v1")
    monkeypatch.setenv("REX_LLM_MODEL", "slow")
    from rex.explain.app import serve

    server = serve(0, use_llm=True)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    port = server.server_address[1]
    try:
        assert request(port, "POST", "/api/generate", {})[0] == 200
        asking = threading.Thread(
            target=request, args=(port, "POST", "/api/ask", {"question": QUESTION})
        )
        asking.start()
        time.sleep(1.0)  # the question is now waiting for the LLM
        started = time.monotonic()
        assert request(port, "GET", "/api/state")[0] == 200
        assert time.monotonic() - started < 1.5
        asking.join(timeout=60)
    finally:
        server.shutdown()
        server.server_close()
        llm.shutdown()


def raw_exchange(port, data: bytes) -> tuple[int, str]:
    """Send ``data`` as it is on a socket (``Connection: close``); the status and body text."""
    import socket

    with socket.create_connection(("127.0.0.1", port), timeout=60) as s:
        s.sendall(data)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    head, _, body = reply.partition(b"\r\n\r\n")
    return int(head.split()[1]), body.decode()


def post_head(port, extra: str) -> bytes:
    return (
        f"POST /api/generate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
        f"Content-Type: application/json\r\n{extra}\r\n"
    ).encode()


def chunked(payload: bytes, size: int = 7) -> bytes:
    """``payload`` in HTTP/1.1 chunks of ``size`` bytes."""
    parts = [payload[i : i + size] for i in range(0, len(payload), size)]
    return b"".join(b"%x\r\n%s\r\n" % (len(p), p) for p in parts) + b"0\r\n\r\n"


@pytest.mark.parametrize("length", ["-1", "12abc", "1e3"])
def test_a_malformed_length_is_refused_before_the_body_is_read(port, length):
    """Only the head is sent: the 400 comes without waiting for a body that never arrives."""
    got, _ = raw_exchange(port, post_head(port, f"Content-Length: {length}\r\n"))
    assert got == 400
    assert request(port, "GET", "/api/state")[0] == 200  # the app still serves


def test_an_absent_length_is_411_not_an_empty_body(port):
    """A POST without Content-Length gets 411, not an empty request."""
    got, answer = raw_exchange(port, post_head(port, "") + b"{}")
    assert got == 411 and "needs a Content-Length" in answer


@pytest.mark.parametrize(
    ("payload", "status", "message"),
    [
        (b"[1,2]", 400, "expected a JSON object, got list"),
        (b'{"include": "Kinkaku-ji Temple"}', 400, "include must be a list"),
        (b" " * (MAX_BODY + 1), 413, f"over {MAX_BODY} bytes"),
    ],
)
def test_chunked_bodies_are_read_as_sent_and_capped(port, payload, status, message):
    """A chunked body is parsed, never taken as ``{}``; past the cap it is refused."""
    size = 4096 if len(payload) > 100 else 3
    extra = "Transfer-Encoding: chunked\r\n"
    got, answer = raw_exchange(port, post_head(port, extra) + chunked(payload, size))
    assert got == status and message in json.loads(answer)["error"]
    assert request(port, "GET", "/api/state")[1]["route"] is None  # nothing was generated


def test_json_nested_too_deeply_is_400_not_500(port):
    """30,000 nested lists (60 KB): a 400 that says so."""
    deep = b"[" * 30_000 + b"]" * 30_000
    status, answer, _ = request(port, "POST", "/api/generate", raw=deep)
    assert status == 400 and "nests too deeply" in answer["error"]


def test_an_unknown_cookie_gets_a_fresh_session_of_its_own(port):
    """A stale cookie never joins the shared session: a new one, a new cookie and a notice."""
    _, shared, _ = request(port, "GET", "/api/state")
    status, answer, headers = request(
        port, "POST", "/api/generate", {}, headers={"Cookie": "rex_session=stale-token"}
    )
    assert status == 200 and "expired" in answer["notice"]
    cookie = headers["Set-Cookie"].split(";")[0]
    assert cookie.startswith("rex_session=") and cookie != "rex_session=stale-token"
    assert request(port, "GET", "/api/state")[1] == shared  # the shared session is untouched
    status, again, headers = request(port, "GET", "/api/state", headers={"Cookie": cookie})
    assert status == 200 and "notice" not in again and "Set-Cookie" not in headers


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 30) | st.floats() | st.text(max_size=12),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=10,
)
KYOTO_NAMES = list(kyoto_tour().names)
API_BODIES = st.fixed_dictionaries(
    {},
    optional={
        "include": JSON_VALUES | st.lists(st.sampled_from(KYOTO_NAMES) | st.text(max_size=6)),
        "windows": JSON_VALUES
        | st.dictionaries(
            st.sampled_from(KYOTO_NAMES),
            st.lists(
                st.sampled_from(["09:00", "9:00", "24:00", "０９:００", "25:00", "17:30", ""])
                | JSON_VALUES,
                max_size=3,
            ),
            max_size=3,
        ),
        "question": JSON_VALUES | st.text(max_size=40),
    },
)


@fuzz_settings(40)
@given(
    path=st.sampled_from(["/api/generate", "/api/ask", "/api/accept", "/api/keep", "/api/nope"]),
    body=API_BODIES | JSON_VALUES,
)
def test_any_json_body_gets_an_answer_or_a_4xx_and_a_failure_changes_nothing(port, path, body):
    """Generated bodies on every endpoint: 200, or a 4xx naming the problem in one line with
    the session unchanged; never a 5xx."""
    _, before, _ = request(port, "GET", "/api/state")
    status, answer, _ = request(port, "POST", path, raw=json.dumps(body).encode())
    assert status == 200 or 400 <= status < 500, (status, answer)
    if status != 200:
        assert answer["error"] and "\n" not in answer["error"]
        assert request(port, "GET", "/api/state")[1] == before


def test_questions_the_route_cannot_take_are_refused_in_stop_names(port):
    """An earlier stop, the start, the stop the route takes: each refusal names stops,
    never node ids or steps."""
    _, state, _ = request(port, "POST", "/api/generate", {})
    stops = state["route"]["stops"]
    questions = {
        f"Why {stops[3]} after {stops[2]} instead of {stops[1]}?": "visited earlier in the route",
        f"Why {stops[2]} after {stops[1]} instead of {stops[0]}?": "cannot return to Kyoto Station",
        f"Why {stops[2]} after {stops[1]} instead of {stops[2]}?": "is where the route goes",
    }
    for question, message in questions.items():
        status, answer, _ = request(port, "POST", "/api/ask", {"question": question})
        assert status == 400 and message in answer["error"], (question, answer)
        assert "node " not in answer["error"] and "step " not in answer["error"]


def test_no_destination_chosen_is_said_in_tour_words(port):
    """Choosing no destination is refused in one plain sentence."""
    status, answer, _ = request(port, "POST", "/api/generate", {"include": []})
    assert status == 400 and answer["error"] == "Choose at least one destination to visit."
