"""A small web app for one tour: pick destinations, generate the route, ask why-not questions.

``rex app`` serves it on 127.0.0.1 (Starlette on uvicorn, nothing fetched from the
internet: routes are drawn on the destinations' coordinates as SVG). Each browser has
its own session (a cookie); cookie-less API clients share one.

- ``GET /`` the page; ``GET /api/state`` the current state;
- ``POST /api/generate`` ``{"include": [names], "windows": {name: ["hh:mm", "hh:mm"]}}``
  solves the tour over the chosen destinations;
- ``POST /api/ask`` ``{"question": "Why ... after ... instead of ...?"}`` explains;
- ``POST /api/accept`` takes the counterfactual route (destinations it cannot
  reach leave the tour); ``POST /api/keep`` keeps the current route;
  ``POST /api/reset`` goes back to the packaged tour.

Every answer is JSON; errors are ``{"error": "..."}`` with a 4xx status (a 500 only
for a fault of the app itself). Requests are served only under a loopback host name
and, for posts, only from the app's own page, as JSON of bounded size.
"""

from __future__ import annotations

import json
from importlib import resources

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from rex.errors import RexError
from rex.explain.kyoto import Tour, kyoto_tour
from rex.explain.server import AppServer
from rex.explain.sessions import Session, Sessions

MAX_BODY = 64 * 1024  # bytes; every request the page sends is far smaller
COOKIE = "rex_session"
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")
EXPIRED_NOTICE = "your earlier session had expired; this is a new one"


class RequestRefused(Exception):
    """A request the app does not serve: status and reason."""

    def __init__(self, status: int, reason: str) -> None:
        super().__init__(reason)
        self.status = status


def _page() -> bytes:
    return resources.files("rex.explain").joinpath("static", "app.html").read_bytes()


def _respond(status: int, body: dict | bytes, cookie: str | None = None) -> Response:
    """An answer that is never sniffed or cached, with the browser's new cookie if any."""
    if isinstance(body, bytes):
        response: Response = Response(body, status, media_type="text/html; charset=utf-8")
    else:
        response = JSONResponse(body, status)
    response.headers["X-Content-Type-Options"] = "nosniff"
    response.headers["Cache-Control"] = "no-store"
    if cookie:
        response.set_cookie(COOKIE, cookie, path="/", httponly=True, samesite="strict")
    return response


def _port(request: Request) -> int:
    return request.scope["server"][1]


def _check_host(request: Request) -> None:
    """Only loopback names: a page on another site cannot reach us by DNS rebinding.

    Not Starlette's TrustedHostMiddleware: it ignores the port and answers in plain text,
    where the app names the address to open instead.
    """
    host = (request.headers.get("host") or "").strip().lower()
    port = _port(request)
    if host not in {f"{h}:{port}" for h in LOOPBACK_HOSTS}:
        raise RequestRefused(403, f"host {host!r} is not served; open http://127.0.0.1:{port}/")


async def _json_body(request: Request) -> dict:
    """JSON from the app's own page only, of bounded size; the body as a dict.

    uvicorn's parser has already refused malformed lengths (a negative or non-numeric
    Content-Length is a 400 before any byte of the body is read); chunked bodies are
    read, but never past :data:`MAX_BODY`.
    """
    origin = request.headers.get("origin")
    port = _port(request)
    if origin is not None and origin.lower() not in {f"http://{h}:{port}" for h in LOOPBACK_HOSTS}:
        raise RequestRefused(403, f"requests from {origin!r} are not accepted")
    kind = (request.headers.get("content-type") or "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise RequestRefused(415, f"expected Content-Type application/json, got {kind!r}")
    given = request.headers.get("content-length")
    chunked = "chunked" in (request.headers.get("transfer-encoding") or "").lower()
    if given is None and not chunked:
        # HTTP reads no length as no body; the page always sends one, so this is a client bug
        raise RequestRefused(411, "a request body needs a Content-Length (or chunked encoding)")
    if given is not None and int(given) > MAX_BODY:
        raise RequestRefused(413, f"request body of {given} bytes; at most {MAX_BODY}")
    raw = bytearray()
    async for chunk in request.stream():
        raw += chunk
        if len(raw) > MAX_BODY:
            raise RequestRefused(413, f"request body over {MAX_BODY} bytes")
    try:
        body = json.loads(bytes(raw) or b"{}")
    except (ValueError, UnicodeDecodeError):
        raise RequestRefused(400, "the request body is not valid JSON") from None
    except RecursionError:
        raise RequestRefused(400, "the request body nests too deeply") from None
    if not isinstance(body, dict):
        raise RequestRefused(400, f"expected a JSON object, got {type(body).__name__}")
    return body


def _with_notice(answer: dict, cookie: str | None) -> dict:
    """``answer``, with a notice when the browser's earlier session was gone (a new cookie)."""
    return answer if cookie is None else {**answer, "notice": EXPIRED_NOTICE}


def _post_action(session: Session, action: str, body: dict) -> dict:
    """What ``POST /api/<action>`` does to ``session`` (run in a worker thread)."""
    if action == "generate":
        return session.run(session.generate, body.get("include"), body.get("windows"))
    if action == "ask":
        question = body.get("question", "")
        if not isinstance(question, str):
            raise RequestRefused(400, "question must be a string")
        return session.answer(question)  # outside the lock: an LLM call may take seconds
    if action == "accept":
        return session.run(session.accept)
    if action == "keep":
        return session.run(session.keep)
    if action == "reset":
        return session.run(session.reset)
    raise RequestRefused(404, f"no endpoint /api/{action}")


def create_app(sessions: Sessions) -> Starlette:
    """The ASGI application serving ``sessions``."""

    async def guarded(request: Request, work) -> Response:
        """Check the host, run ``work``; every failure is a JSON answer, never a dropped
        connection or a traceback in the server's log."""
        try:
            _check_host(request)
            return await work()
        except RequestRefused as exc:
            return _respond(exc.status, {"error": str(exc)})
        except RexError as exc:
            return _respond(400, {"error": str(exc)})
        except Exception as exc:  # a fault of the app: said, and the app keeps serving
            return _respond(500, {"error": f"internal error ({type(exc).__name__}): {exc}"})

    async def page(request: Request) -> Response:
        async def work():
            token = request.cookies.get(COOKIE)
            cookie = None if sessions.known(token) else sessions.new()[0]
            return _respond(200, _page(), cookie)

        return await guarded(request, work)

    async def state(request: Request) -> Response:
        async def work():
            session, cookie = sessions.resolve(request.cookies.get(COOKIE))
            answer = await run_in_threadpool(session.current)
            return _respond(200, _with_notice(answer, cookie), cookie)

        return await guarded(request, work)

    async def post(request: Request) -> Response:
        async def work():
            body = await _json_body(request)
            session, cookie = sessions.resolve(request.cookies.get(COOKIE))
            action = request.path_params["action"]
            answer = await run_in_threadpool(_post_action, session, action, body)
            return _respond(200, _with_notice(answer, cookie), cookie)

        return await guarded(request, work)

    async def not_found(request: Request, exc: Exception) -> Response:
        async def work():
            return _respond(404, {"error": f"no page {request.url.path}"})

        return await guarded(request, work)

    async def not_allowed(request: Request, exc: Exception) -> Response:
        async def work():
            return _respond(405, {"error": f"{request.method} is not served on {request.url.path}"})

        return await guarded(request, work)

    routes = [
        Route("/", page, methods=["GET"]),
        Route("/index.html", page, methods=["GET"]),
        Route("/api/state", state, methods=["GET"]),
        Route("/api/{action}", post, methods=["POST"]),
    ]
    return Starlette(routes=routes, exception_handlers={404: not_found, 405: not_allowed})


def serve(
    port: int = 8501, use_llm: bool = False, tour: Tour | None = None, classifier=None
) -> AppServer:
    """A server on 127.0.0.1:``port`` (0: any free port); call ``serve_forever`` on it.

    ``classifier``: a loaded edge classifier that labels the explanations' intentions
    (default: the exact annotator, instant on a tour's few stops).
    """
    sessions = Sessions(tour or kyoto_tour(), use_llm=use_llm, classifier=classifier)
    return AppServer(create_app(sessions), port)
