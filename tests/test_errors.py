"""Tests of the one choice check every "pick one of these" setting uses."""

import pytest

from rex.errors import RexError, UnsupportedError, check_choice


def test_a_choice_is_returned():
    """A value among the choices comes back unchanged."""
    assert check_choice("fast", ("fast", "exact"), "strategy") == "fast"


def test_an_unknown_value_names_itself_and_the_choices():
    """The error names the setting, the value and every choice, in the given order."""
    with pytest.raises(
        UnsupportedError, match=r"^unknown strategy 'lazy': expected one of \['fast', 'exact'\]$"
    ):
        check_choice("lazy", ("fast", "exact"), "unknown strategy", UnsupportedError)


def test_an_override_key_is_joined_without_a_space():
    """A name ending in '=' reads as the override the user typed."""
    with pytest.raises(RexError, match=r"^problem='vrp': expected one of"):
        check_choice("vrp", {"tsptw": 1}, "problem=")


def test_a_set_of_choices_is_listed_sorted():
    """A set has no order of its own, so its choices are listed sorted."""
    with pytest.raises(RexError, match=r"\['a', 'b', 'c'\]"):
        check_choice("z", {"c", "a", "b"}, "letter")


def test_an_unhashable_value_is_refused_not_crashed():
    """A list from a JSON file is not a choice, and says so instead of raising TypeError."""
    with pytest.raises(RexError, match=r"^mode \[1, 2\]: expected one of"):
        check_choice([1, 2], {"a": 1}, "mode")
