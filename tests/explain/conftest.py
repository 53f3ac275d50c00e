"""The tour app on a free loopback port, for the API, abuse and browser tests."""

from __future__ import annotations

import contextlib
import threading

import pytest

from rex.explain.app import serve

QUESTION = "Why do we visit Ginkaku-ji Temple after Fushimi-Inari Shrine, instead of Kiyomizu-dera?"


@contextlib.contextmanager
def running_app(tour=None, classifier=None):
    """``(port, url)`` of an app serving ``tour`` (Kyoto by default); stopped on exit."""
    server = serve(0, tour=tour, classifier=classifier)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    port = server.server_address[1]
    try:
        yield port, f"http://127.0.0.1:{port}"
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture
def app():
    """The app's base URL."""
    with running_app() as (_, url):
        yield url


@pytest.fixture
def port():
    """The app's port."""
    with running_app() as (number, _):
        yield number
