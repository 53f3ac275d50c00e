"""Headless Debian Chromium through Playwright for the browser tests (skips without either)."""

from __future__ import annotations

import contextlib
import shutil
from pathlib import Path

import pytest

SCREENSHOTS = Path(__file__).resolve().parents[1] / "out" / "screenshots"
# without the background-networking flags Chromium keeps dialling out of the closed network
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@contextlib.contextmanager
def headless_browser():
    """Headless Chromium (new contexts are separate browsers: own cookies); closes on exit."""
    playwright = pytest.importorskip("playwright.sync_api")
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=FLAGS)
        try:
            yield browser
        finally:
            browser.close()


@contextlib.contextmanager
def headless_page(width: int, height: int):
    """A fresh page in headless Chromium; the browser closes on exit."""
    with headless_browser() as browser:
        yield browser.new_page(viewport={"width": width, "height": height})
