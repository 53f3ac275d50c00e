"""Losses on a hand-computed batch: CE, CBCE, step-wise CBCE (paper and reference forms)."""

from __future__ import annotations

import math

import pytest

torch = pytest.importorskip("torch")

from rex.model.inputs import IGNORE  # noqa: E402
from rex.model.loss_config import LossConfig, LossConfigError  # noqa: E402
from rex.model.losses import edge_loss, stepwise_weights  # noqa: E402

# three routes: A (2 steps, labels 0 1), B (2 steps, labels 0 0), C (1 step, label 1, padded)
X = [[0.5, -1.0], [2.0, 0.3], [-0.7, 9.9]]  # logit of class 0 per step (class 1 has logit 0)
LABELS = [[0, 1], [0, 0], [1, IGNORE]]


def nll(x, label):
    """-log softmax([x, 0])[label]."""
    return math.log1p(math.exp(-x)) if label == 0 else math.log1p(math.exp(x))


A0, A1 = nll(X[0][0], 0), nll(X[0][1], 1)
B0, B1 = nll(X[1][0], 0), nll(X[1][1], 0)
C0 = nll(X[2][0], 1)


def batch():
    logits = torch.zeros(3, 2, 2, dtype=torch.float64)
    logits[..., 0] = torch.tensor(X, dtype=torch.float64)
    return logits, torch.tensor(LABELS)


def loss(name, **kw):
    logits, labels = batch()
    return float(edge_loss(logits, labels, LossConfig(name, beta=0.5, **kw)))


def test_cross_entropy_is_the_mean_over_real_steps():
    """Cross-entropy averages over real steps, not padding."""
    assert loss("ce") == pytest.approx((A0 + A1 + B0 + B1 + C0) / 5)


def test_class_balanced_ce_weights_by_batch_counts():
    """Class 0 seen 3 times (w = 0.5 / 0.875), class 1 twice (w = 0.5 / 0.75)."""
    w0, w1 = 0.5 / (1 - 0.5**3), 0.5 / (1 - 0.5**2)
    expected = (w0 * (A0 + B0 + B1) + w1 * (A1 + C0)) / (3 * w0 + 2 * w1)
    assert loss("cbce") == pytest.approx(expected)


def test_stepwise_cbce_paper_form_is_the_raw_weighted_sum_of_eq5():
    """Length-2 group: step 0 has class 0 twice (w = 2/3), step 1 each class once (w = 1)."""
    expected = 2 / 3 * (A0 + B0) + A1 + B1 + C0
    assert loss("scbce") == pytest.approx(expected)


def test_stepwise_cbce_reference_form_normalises_per_step_and_scales_groups():
    """Weighted mean per step, summed over steps, times B_g / B (the reference code's form)."""
    expected = 2 / 3 * ((A0 + B0) / 2 + (A1 + B1) / 2) + 1 / 3 * C0
    assert loss("scbce", scbce_form="reference") == pytest.approx(expected)


def test_an_absent_class_does_not_break_class_balancing():
    """Every label 0 (the reference crashed when the top class was absent)."""
    logits = torch.zeros(2, 3, 3)
    labels = torch.zeros(2, 3, dtype=torch.long)
    for name in ("cbce", "scbce"):
        assert float(edge_loss(logits, labels, LossConfig(name))) > 0


def test_padding_never_contributes():
    """Changing the logits of a padded step leaves every loss unchanged."""
    logits, labels = batch()
    for name in ("ce", "cbce", "scbce"):
        before = float(edge_loss(logits, labels, LossConfig(name)))
        changed = logits.clone()
        changed[2, 1] = torch.tensor([50.0, -50.0], dtype=torch.float64)
        assert float(edge_loss(changed, labels, LossConfig(name))) == pytest.approx(before)


def test_unknown_loss_and_bad_beta_are_named():
    """An unknown loss and a beta outside [0, 1) are refused by name."""
    with pytest.raises(LossConfigError, match="'focal'"):
        LossConfig("focal")
    with pytest.raises(LossConfigError, match="beta"):
        LossConfig("cbce", beta=1.0)


def test_label_smoothing_matches_torch_cross_entropy_and_zero_is_the_plain_loss():
    """epsilon 0.1: torch's smoothed cross-entropy on the real steps; epsilon 0: unchanged."""
    logits, labels = batch()
    valid = labels != IGNORE
    smoothed = torch.nn.functional.cross_entropy(logits[valid], labels[valid], label_smoothing=0.1)
    assert loss("ce", label_smoothing=0.1) == pytest.approx(float(smoothed))
    assert loss("ce", label_smoothing=0.0) == loss("ce")
    # a smoothed target costs a confident right answer more: the weighted losses grow too
    for name in ("cbce", "scbce"):
        assert loss(name, label_smoothing=0.2) != pytest.approx(loss(name))


def test_label_smoothing_outside_zero_to_one_is_named():
    """Label smoothing outside [0, 1) is refused with its value."""
    with pytest.raises(LossConfigError, match=r"label_smoothing must lie in \[0, 1\), got 1\.0"):
        LossConfig("ce", label_smoothing=1.0)


def test_stepwise_weights_count_each_class_per_step_within_a_length_group():
    """Two length-2 routes share step counts; the length-3 route is its own group; padding 0."""
    labels = torch.tensor([[0, 0, IGNORE], [0, 1, IGNORE], [1, 1, 1]])
    weights = stepwise_weights(labels, num_classes=2, beta=0.5)
    twice = 0.5 / (1 - 0.5**2)  # class 0 at step 0, seen twice in the length-2 group
    expected = torch.tensor([[twice, 1.0, 0.0], [twice, 1.0, 0.0], [1.0, 1.0, 1.0]])
    assert torch.allclose(weights.weight, expected.to(weights.weight.dtype))
    assert weights.count.tolist() == [[2, 1, 0], [2, 1, 0], [1, 1, 1]]
    assert weights.groups == 2
    assert weights.group.tolist() == [0, 0, 1]
    assert weights.cell[2].tolist() == [3, 4, 5]  # group 1 * T + step
