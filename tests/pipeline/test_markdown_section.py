"""A generated markdown block between two markers is replaced in place, the text around it kept."""

from __future__ import annotations

from pipeline.markdown_section import replace_between


def test_the_block_between_the_markers_is_replaced_and_one_blank_line_kept_after_it():
    """replace_between swaps what stands between the markers and keeps the rest."""
    text = "above\n\n<!-- a -->\nold\n<!-- b -->\n\n\nbelow\n"
    assert replace_between(text, "<!-- a -->", "<!-- b -->", "new\n") == (
        "above\n\n<!-- a -->\nnew\n<!-- b -->\n\nbelow\n"
    )
    assert replace_between("<!-- a -->\nx\n<!-- b -->", "<!-- a -->", "<!-- b -->", "y\n") == (
        "<!-- a -->\ny\n<!-- b -->\n"
    )


def test_a_text_without_both_markers_in_order_gives_none():
    """No begin marker, or no end marker after it: None, for the caller to decide."""
    assert replace_between("plain\n", "<!-- a -->", "<!-- b -->", "new\n") is None
    assert replace_between("<!-- b -->\n<!-- a -->\n", "<!-- a -->", "<!-- b -->", "x\n") is None
