"""Agreement metrics on hand-computed cases."""

import numpy as np
import pytest

from rex.metrics import accuracy, macro_f1, per_class_f1


def test_f1_by_hand():
    truth, predicted = [0, 0, 1, 1, 1], [0, 1, 1, 1, 0]
    # class 0: tp 1, |truth| 2, |pred| 2 -> 0.5; class 1: tp 2, 3, 3 -> 2/3
    assert per_class_f1(truth, predicted, 2).tolist() == pytest.approx([0.5, 2 / 3])
    assert macro_f1(truth, predicted, 2) == pytest.approx((0.5 + 2 / 3) / 2)
    assert accuracy(truth, predicted) == pytest.approx(0.6)


def test_absent_class_is_ignored_and_shapes_checked():
    assert np.isnan(per_class_f1([0, 0], [0, 0], 3)[2])
    assert macro_f1([0, 0], [0, 0], 3) == 1.0
    with pytest.raises(ValueError, match="differ in shape"):
        macro_f1([0], [0, 1], 2)
