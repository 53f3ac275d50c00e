"""A job's wall time in words: hours, minutes or seconds."""

import pytest

from rex.wall_time import wall_time


@pytest.mark.parametrize(
    ("seconds", "words"),
    [
        (9360, "2.6 h"),
        (3600, "1.0 h"),
        (3599, "1.0 h"),  # never "60 min"
        (3569, "59 min"),
        (1920, "32 min"),
        (60, "1 min"),
        (59.6, "1 min"),  # never "60 s"
        (59.4, "59 s"),
        (0, "0 s"),
    ],
)
def test_a_wall_time_reads_in_the_largest_unit_it_fills(seconds, words):
    """From an hour in hours, from a minute in minutes, else in seconds: never "0.0 h"."""
    assert wall_time(seconds) == words
