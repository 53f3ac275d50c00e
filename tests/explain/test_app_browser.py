"""The app in headless Chromium as its users meet it: a phone, a failed edit, two tabs, hostile names."""

from __future__ import annotations

import dataclasses

import pytest

from rex.explain.kyoto import kyoto_tour
from tests.browser import SCREENSHOTS, headless_browser
from tests.explain.conftest import QUESTION, running_app

pytestmark = pytest.mark.slow


def ask(page, question=QUESTION, expect="Geishinkan"):
    page.fill("#question", question)
    page.click("#ask")
    page.wait_for_function(f"document.getElementById('chat').textContent.includes({expect!r})")


def test_a_phone_sees_the_whole_app_without_sideways_scrolling(app):
    with headless_browser() as browser:
        page = browser.new_page(viewport={"width": 390, "height": 844})
        page.goto(app)
        page.click("#generate")
        page.wait_for_selector("#itinerary li")
        ask(page)
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= 391, f"the page is {width} px wide on a 390 px screen"
        chat = page.locator("#chat").bounding_box()
        assert chat["width"] > 300  # the chat gets the screen's width, not a sliver
        assert page.locator("#actual text").filter(has_text="1").count() >= 1  # stop numbers
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENSHOTS / "app-phone.png"), full_page=True)


def test_a_failed_generate_changes_nothing_on_the_page(app):
    with headless_browser() as browser:
        page = browser.new_page(viewport={"width": 1366, "height": 900})
        page.goto(app)
        page.click("#generate")
        page.wait_for_selector("#itinerary li")
        before = page.locator("#itinerary").inner_text()
        # Kinkaku-ji can only be reached after 07:05: the server refuses, nothing changes
        row = page.locator("#destinations tbody tr").nth(1)
        row.locator("input").nth(1).fill("07:00")
        row.locator("input").nth(2).fill("07:05")
        page.click("#generate")
        page.wait_for_function("document.querySelector('#chat .error') !== null")
        assert (
            "cannot be reached before it closes" in page.locator("#chat .error").last.inner_text()
        )
        assert page.locator("#itinerary").inner_text() == before
        assert row.locator("input").nth(2).input_value() == "07:05"  # the user's edit is kept
        assert "wrong" in row.get_attribute("class")  # and the row the message is about marked
        assert page.locator("#destinations tr.wrong").count() == 1
        row.locator("input").nth(1).fill("4pm")
        page.click("#generate")
        page.wait_for_function("document.querySelectorAll('#chat .error').length === 2")
        assert "use HH:MM" in page.locator("#chat .error").last.inner_text()
        assert page.locator("#destinations tr.wrong").count() == 1


def test_two_tabs_do_not_see_each_others_route(app):
    with headless_browser() as browser:
        first, second = browser.new_context().new_page(), browser.new_context().new_page()
        first.goto(app)
        second.goto(app)
        first.click("#generate")
        first.wait_for_selector("#itinerary li")
        ask(first)
        first.click("#accept")
        first.wait_for_function(
            "document.getElementById('actual-title').textContent === 'Current route'"
        )
        second.reload()
        second.wait_for_selector("#status")
        assert second.locator("#itinerary li").count() == 0  # the second tab has no route yet
        second.click("#generate")
        second.wait_for_selector("#itinerary li")
        ask(second)  # its own route still has Kyoto Geishinkan to lose


def test_markdown_is_rendered_and_names_are_never_markup():
    tour = kyoto_tour()
    hostile = "<img src=x onerror=alert(1)>"
    names = (tour.names[0], hostile, *tour.names[2:])
    with (
        running_app(dataclasses.replace(tour, names=names)) as (_, url),
        headless_browser() as browser,
    ):
        page = browser.new_page(viewport={"width": 1366, "height": 900})
        dialogs = []
        page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
        page.goto(url)
        page.click("#generate")
        page.wait_for_selector("#itinerary li")
        ask(page)
        assert page.locator("#chat strong").count() >= 1  # **bold** rendered, not printed
        assert "**" not in page.locator("#chat").inner_text()
        assert page.locator("#chat details summary").count() >= 1  # jargon behind a toggle
        assert hostile in page.locator("#destinations").inner_text()  # shown as text
        assert page.locator("img").count() == 0 and not dialogs
        page.screenshot(path=str(SCREENSHOTS / "app-answer.png"), full_page=True)
