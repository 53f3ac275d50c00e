"""The app under hostile but fair use: bad bodies, foreign pages, bursts, several browsers."""

from __future__ import annotations

import http.client
import json
from concurrent.futures import ThreadPoolExecutor

import pytest

from rex.explain.app import MAX_BODY
from tests.explain.conftest import QUESTION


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
    return answer.status, json.loads(data) if is_json else data, dict(answer.getheaders())


def test_a_failed_generate_changes_nothing(port):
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
    status, answer, _ = request(port, "POST", "/api/generate", raw=raw)
    assert status == 400 and message in answer["error"]
    assert request(port, "GET", "/api/state")[0] == 200  # the app still serves


def test_foreign_pages_and_hosts_are_refused(port):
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
    status, answer, _ = request(port, "POST", "/api/ask", raw=b" " * (MAX_BODY + 1))
    assert status == 413 and str(MAX_BODY) in answer["error"]


def test_fifty_concurrent_questions_are_all_answered(port):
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
    first, second = {"Cookie": cookie_of(port)}, {"Cookie": cookie_of(port)}
    assert first != second
    assert request(port, "POST", "/api/generate", {}, headers=first)[0] == 200
    assert request(port, "POST", "/api/ask", {"question": QUESTION}, headers=first)[0] == 200
    status, answer, _ = request(port, "POST", "/api/ask", {"question": QUESTION}, headers=second)
    assert status == 400 and "generate a route first" in answer["error"]
    assert request(port, "GET", "/api/state", headers=second)[1]["route"] is None
    assert request(port, "POST", "/api/accept", {}, headers=first)[0] == 200


def test_a_destination_left_out_is_named_as_not_in_the_tour(port):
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
    status, answer, _ = request(
        port, "POST", "/api/generate", {"windows": {"Kinkaku-ji Temple": ["07:00", "07:05"]}}
    )
    assert (
        status == 400 and "Kinkaku-ji Temple cannot be reached before it closes" in answer["error"]
    )
    assert "infeasible prefix" not in answer["error"]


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


def raw_exchange(port, data: bytes) -> tuple[int, dict]:
    """Send ``data`` as it is on a socket; the answer's status and JSON body."""
    import socket

    with socket.create_connection(("127.0.0.1", port), timeout=60) as s:
        s.sendall(data)
        s.shutdown(socket.SHUT_WR)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    head, _, body = reply.partition(b"\r\n\r\n")
    return int(head.split()[1]), json.loads(body)


def post_head(port, extra: str) -> bytes:
    return (
        f"POST /api/generate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
        f"Content-Type: application/json\r\n{extra}\r\n"
    ).encode()


@pytest.mark.parametrize(
    ("extra", "body", "status", "message"),
    [
        ("Content-Length: -1\r\n", b"x" * 200_000, 400, "Content-Length -1 is negative"),
        ("Transfer-Encoding: chunked\r\n", b"5\r\n[1,2]\r\n0\r\n\r\n", 411, "chunked"),
        ("", b"{}", 411, "needs a Content-Length"),
    ],
)
def test_bodies_the_server_does_not_measure_are_refused_unread(port, extra, body, status, message):
    """Negative, absent or chunked lengths: refused before reading, never taken as ``{}``."""
    got, answer = raw_exchange(port, post_head(port, extra) + body)
    assert got == status and message in answer["error"]
    assert request(port, "GET", "/api/state")[0] == 200  # the app still serves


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
