"""A table row's notes, each kind of remark said once."""

from pipeline.table1.notes import merge_notes


def test_a_row_says_each_kind_of_note_once():
    """Splits repeating a remark with their own figures leave the first split's remark."""
    notes = [
        "timed on 10000 warm routes; bf16 19.07 s / 10K",
        "timed on 4665 warm routes; bf16 19.66 s / 10K",
        "made the labels: 100 % by construction",
    ]
    assert merge_notes(notes) == (
        "timed on 10000 warm routes; bf16 19.07 s / 10K; made the labels: 100 % by construction"
    )


def test_remarks_of_other_kinds_all_stay_in_order():
    """Different remarks are all kept, in the order the splits gave them."""
    assert merge_notes(["b", "a; b", "c"]) == "b; a; c"
