"""uvicorn serving an ASGI app on a loopback socket, with ``http.server``'s calling shape.

The socket is bound before the server starts, so the port is known at once (port 0
picks a free one) and connections made before uvicorn's loop runs wait in the backlog.
uvicorn runs in a thread of its own: it then installs no signal handlers, and the
caller's (``rex``'s one-line stop on SIGTERM, Ctrl-C) stay in charge.
"""

from __future__ import annotations

import logging
import socket
import threading

import uvicorn

BACKLOG = 128  # bursts of a page's parallel requests wait instead of being refused
STOP_SECONDS = 10.0


class AppServer:
    """An ASGI ``app`` on 127.0.0.1:``port``.

    Parameters
    ----------
    app
        The ASGI application.
    port
        The port to listen on; 0 picks a free one (read it from ``server_address``).
    """

    def __init__(self, app, port: int) -> None:
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._socket.bind(("127.0.0.1", port))
        except OSError:
            self._socket.close()
            raise
        self._socket.listen(BACKLOG)
        self.server_address: tuple[str, int] = self._socket.getsockname()
        config = uvicorn.Config(
            app,
            loop="asyncio",
            http="h11",  # the strict parser: malformed lengths and framing are refused
            lifespan="off",
            log_config=None,  # rex prints its own address; nothing else to log
            access_log=False,
            backlog=BACKLOG,
            timeout_graceful_shutdown=STOP_SECONDS,
        )
        # a malformed request is answered 400 to its client; it is not news for the terminal
        logging.getLogger("uvicorn.error").setLevel(logging.ERROR)
        self._server = uvicorn.Server(config)
        self._stopped = threading.Event()
        self._thread: threading.Thread | None = None

    def _run(self) -> None:
        try:
            self._server.run(sockets=[self._socket])
        finally:
            self._stopped.set()

    def serve_forever(self) -> None:
        """Serve until :meth:`shutdown` (from another thread) or a signal in this one."""
        self._thread = threading.Thread(target=self._run, name="rex-app", daemon=True)
        self._thread.start()
        # short waits: the main thread stays responsive to SIGTERM and Ctrl-C
        while not self._stopped.wait(0.25):
            pass

    def shutdown(self) -> None:
        """Stop serving and wait (at most a few seconds) for open requests to finish."""
        self._server.should_exit = True
        if self._thread is not None:
            self._stopped.wait(STOP_SECONDS + 2)

    def server_close(self) -> None:
        """Stop if still serving, and release the socket."""
        if self._thread is not None and not self._stopped.is_set():
            self.shutdown()
        self._socket.close()
