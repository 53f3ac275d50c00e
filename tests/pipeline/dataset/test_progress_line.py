"""The progress line of commands that read a whole dataset."""

from __future__ import annotations

from pipeline.dataset.progress_line import ProgressLine


def test_a_long_verify_or_stats_says_how_far_it_is(capsys):
    """The progress line names the work, what is done of all and the time left; the end is silent."""
    progress = ProgressLine("rex data verify: train", "shards", every=0.0)
    progress.started -= 10.0  # 10 s for the first 250 shards: 30 s for the 750 left
    progress(250, 1000)
    progress(1000, 1000)
    assert capsys.readouterr().err == "rex data verify: train 250 of 1,000 shards, 30 s left\n"
    quiet = ProgressLine("rex data stats: train", "samples")  # within its first 5 s: no line
    quiet(10, 128_000)
    assert capsys.readouterr().err == ""
