"""The app in headless Chromium as its users meet it: a phone, a failed edit, two tabs, hostile names."""

from __future__ import annotations

import dataclasses

import pytest

from rex.explain.kyoto import kyoto_tour
from tests.browser import SCREENSHOTS, headless_browser
from tests.explain.conftest import QUESTION, running_app

pytestmark = pytest.mark.browser


def page_with_route(browser, url, width, height):
    """A page of the app at ``url`` in a ``width`` x ``height`` window, its route generated."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(url)
    generate(page)
    return page


def generate(page):
    """Click Generate and wait for the itinerary."""
    page.click("#generate")
    page.wait_for_selector("#itinerary li")


def ask(page, question=QUESTION, expect="Geishinkan"):
    """Ask ``question`` and wait for its answer (the message after the question's own)."""
    before = page.locator("#chat .msg").count()
    page.fill("#question", question)
    page.click("#ask")
    page.wait_for_function(
        f"document.querySelectorAll('#chat .msg').length >= {before + 2}"
        f" && document.querySelector('#chat .msg:last-child').textContent.includes({expect!r})"
    )


def test_a_phone_sees_the_whole_app_without_sideways_scrolling(app):
    """On a 390 px phone screen the app fits its width, the chat included."""
    with headless_browser() as browser:
        page = page_with_route(browser, app, 390, 844)
        ask(page)
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= 391, f"the page is {width} px wide on a 390 px screen"
        chat = page.locator("#chat").bounding_box()
        assert chat["width"] > 300  # the chat gets the screen's width, not a sliver
        assert page.locator("#actual text").filter(has_text="1").count() >= 1  # stop numbers
        # the first screen holds the question, the answer and the map; the table is folded
        assert page.locator("#tour").get_attribute("open") is None
        assert page.locator("#question").bounding_box()["y"] < 844
        assert page.locator("#actual").bounding_box()["y"] < 844 * 0.75
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENSHOTS / "app-phone.png"), full_page=True)


def test_a_failed_generate_changes_nothing_on_the_page(app):
    """A refused generate leaves the itinerary as it was, says why and marks the row."""
    with headless_browser() as browser:
        page = page_with_route(browser, app, 1366, 900)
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
    """Two browser contexts keep their own routes."""
    with headless_browser() as browser:
        first, second = browser.new_context().new_page(), browser.new_context().new_page()
        first.goto(app)
        second.goto(app)
        generate(first)
        ask(first)
        first.click("#accept")
        first.wait_for_function(
            "document.getElementById('actual-title').textContent === 'Current route'"
        )
        second.reload()
        second.wait_for_selector("#status")
        assert second.locator("#itinerary li").count() == 0  # the second tab has no route yet
        generate(second)
        ask(second)  # its own route still has Kyoto Geishinkan to lose


def test_markdown_is_rendered_and_names_are_never_markup():
    """Answers render as markdown, while a destination name holding HTML stays text."""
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
        generate(page)
        ask(page)
        assert page.locator("#chat strong").count() >= 1  # **bold** rendered, not printed
        assert "**" not in page.locator("#chat").inner_text()
        assert page.locator("#chat details summary").count() >= 1  # jargon behind a toggle
        assert hostile in page.locator("#destinations").inner_text()  # shown as text
        assert page.locator("img").count() == 0 and not dialogs
        page.screenshot(path=str(SCREENSHOTS / "app-answer.png"), full_page=True)


MAP_FACTS = """() => {
  const svg = document.getElementById('actual');
  const labels = [...svg.querySelectorAll('text')].filter(t => !/^\\d+$/.test(t.textContent)
    && !t.textContent.endsWith(' km')).map(t => t.getBoundingClientRect());
  const numbers = Object.fromEntries([...svg.querySelectorAll('text')]
    .filter(t => /^\\d+$/.test(t.textContent)).map(t => {
      const r = t.getBoundingClientRect(); return [t.textContent, [r.x + r.width / 2, r.y]]; }));
  const items = [...document.querySelectorAll('#itinerary li')].map(li => ({
    value: li.classList.contains('endpoint') ? null : li.value, stop: li.textContent.split(' (')[0] }));
  // each edge's midpoint, or where another edge crosses near it, its point farthest from the
  // others (a crossing is ambiguous for any map)
  const lines = [...svg.querySelectorAll('line.edge-hit')];
  const ends = lines.map(l => ['x1', 'y1', 'x2', 'y2'].map(k => +l.getAttribute(k)));
  const far = (px, py, [ax, ay, bx, by]) => {
    const dx = bx - ax, dy = by - ay, t = Math.max(0, Math.min(1, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)));
    return Math.hypot(px - ax - t * dx, py - ay - t * dy);
  };
  const ctm = svg.getScreenCTM();
  const hits = ends.map((e, i) => {
    let best = null;
    for (const t of [0.5, 0.4, 0.6, 0.3, 0.7, 0.35, 0.65, 0.45, 0.55]) {
      const x = e[0] + t * (e[2] - e[0]), y = e[1] + t * (e[3] - e[1]);
      const clear = Math.min(...ends.filter((_, j) => j !== i).map(o => far(x, y, o)));
      if (!best || clear > best.clear + 1e-9) best = {x, y, clear};
      if (t === 0.5 && clear > 12) break;  // the midpoint is clear: click there
    }
    const p = new DOMPoint(best.x, best.y).matrixTransform(ctm);
    return [p.x, p.y];
  });
  const overlapping = [];
  labels.forEach((a, i) => labels.slice(i + 1).forEach(b => {
    if (a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height)
      overlapping.push(i);
  }));
  const heads = [...svg.querySelectorAll('marker')].map(m => m.getAttribute('markerUnits'));
  const sizes = [...svg.querySelectorAll('text')].map(t => t.getBoundingClientRect().height);
  return {labels: labels.length, overlapping, items, hits, heads, smallest: Math.min(...sizes),
          numbers: Object.keys(numbers).length};
}"""


@pytest.mark.parametrize(("width", "height"), [(1280, 800), (390, 844)])
def test_the_map_reads_and_clicks_at_laptop_and_phone_width(app, width, height):
    """One numbering for map and itinerary, no label over another, text legible at 390 px,
    arrow heads of one size, and a click at every edge's midpoint starts its question."""
    with headless_browser() as browser:
        page = page_with_route(browser, app, width, height)
        page.locator("#actual").scroll_into_view_if_needed()
        facts = page.evaluate(MAP_FACTS)
        assert facts["overlapping"] == [], facts
        assert facts["smallest"] >= 9, f"text {facts['smallest']:.1f} px tall at {width} px"
        assert set(facts["heads"]) == {"userSpaceOnUse"}  # heads do not grow with the line
        numbered = [i for i in facts["items"] if i["value"] is not None]
        assert [i["value"] for i in numbered] == list(range(1, len(numbered) + 1))
        assert facts["numbers"] == len(numbered)  # the map numbers the same destinations
        stops = page.evaluate("state.route.stops")
        assert len(facts["hits"]) == len(stops) - 1
        for step, (x, y) in enumerate(facts["hits"], start=1):
            page.fill("#question", "")
            page.mouse.click(x, y)
            expected = f"Why {stops[step]} after {stops[step - 1]}, instead of "
            assert page.input_value("#question") == expected, f"edge {step} at ({x:.0f}, {y:.0f})"


def test_the_example_question_the_app_offers_is_one_it_answers(app):
    """The example after Generate is built from the route shown, and asking it works."""
    with headless_browser() as browser:
        page = page_with_route(browser, app, 1280, 800)
        offered = page.locator("#chat .msg").last.inner_text()
        example = offered.split("e.g. “")[1].split("”")[0]
        page.fill("#question", example)
        page.click("#ask")
        # the opening line, the route's, the question, then its answer or an error
        page.wait_for_function("document.querySelectorAll('#chat .msg').length >= 4")
        assert page.locator("#chat .error").count() == 0, page.locator("#chat").inner_text()
