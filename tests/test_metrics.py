"""Agreement metrics on hand-computed cases."""

import numpy as np
import pytest

from rex.metrics import accuracy, macro_f1, per_class_f1


def test_f1_by_hand():
    """Per-class F1, macro-F1 and accuracy equal the hand-worked values."""
    truth, predicted = [0, 0, 1, 1, 1], [0, 1, 1, 1, 0]
    # class 0: tp 1, |truth| 2, |pred| 2 -> 0.5; class 1: tp 2, 3, 3 -> 2/3
    assert per_class_f1(truth, predicted, 2).tolist() == pytest.approx([0.5, 2 / 3])
    assert macro_f1(truth, predicted, 2) == pytest.approx((0.5 + 2 / 3) / 2)
    assert accuracy(truth, predicted) == pytest.approx(0.6)


def test_absent_class_is_ignored_and_shapes_checked():
    """A class absent from both sides is left out of macro-F1; shapes must match."""
    assert np.isnan(per_class_f1([0, 0], [0, 0], 3)[2])
    assert macro_f1([0, 0], [0, 0], 3) == 1.0
    with pytest.raises(ValueError, match="differ in shape"):
        macro_f1([0], [0, 1], 2)


def test_f1_per_step_counts_only_routes_that_reach_the_step():
    """Step 2 exists only in the first route: its F1 is that route's agreement there."""
    from rex.metrics import f1_per_step

    truth = [[0, 1, 1], [0, 1]]
    predicted = [[0, 1, 0], [1, 1]]
    scores = f1_per_step(truth, predicted, 2)
    # step 0: truth 0,0 pred 0,1 -> F1(0) = 2/3, F1(1) = 0 -> 1/3
    assert scores[0] == pytest.approx(1 / 3)
    assert scores[1] == pytest.approx(1.0)
    assert scores[2] == pytest.approx(0.0)


def test_sequential_confusion_uses_routes_of_the_modal_length():
    """Two routes of length 2 and one of length 3: counts per step over the length-2 pair."""
    from rex.metrics import sequential_confusion

    truth = [[0, 1], [1, 1], [0, 0, 0]]
    predicted = [[0, 0], [1, 1], [1, 1, 1]]
    matrix = sequential_confusion(truth, predicted, 2)
    assert matrix.shape == (2, 2, 2)
    assert matrix[0].tolist() == [[1, 0], [0, 1]]
    assert matrix[1].tolist() == [[0, 0], [1, 1]]
    assert sequential_confusion(truth, predicted, 2, length=3)[2].tolist() == [[0, 1], [0, 0]]
