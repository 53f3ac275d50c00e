"""Checkpoint averaging: the mean of the epochs best on validation, kept only if it wins there."""

from __future__ import annotations

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from pipeline.table1.evaluation import classifier_macro_f1, load_split  # noqa: E402
from pipeline.training.averaging import mean_state_dict  # noqa: E402
from pipeline.training.run_record import read_run  # noqa: E402
from pipeline.training.train import train  # noqa: E402
from rex.model import load_classifier  # noqa: E402
from tests.pipeline.training.test_train import tiny_config  # noqa: E402

pytestmark = pytest.mark.training


def test_the_mean_of_the_top_epochs_is_scored_on_validation_and_the_winner_is_the_model(
    tiny_dataset, tmp_path
):
    """Three kept epochs: the record's validation figure is the mean's, recomputed from the
    kept files; the exported classifier is the mean only where it beat the best epoch."""
    config = tiny_config(tmp_path, "avg", "trainer.max_epochs=4", "trainer.average_top_k=3")
    result = train(config, tiny_dataset)
    averaging = result.averaging
    kept = sorted(str(p) for p in (Path(result.run_dir) / "checkpoints" / "top").glob("*.ckpt"))
    assert len(kept) == 3 == len(averaging["epochs"]) and averaging["k"] == 3
    assert set(averaging["epochs"]) <= {1, 2, 3, 4}
    val = load_split(Path(tiny_dataset) / "val", None)
    mean = mean_state_dict(kept)
    model = load_classifier(result.classifier)
    expected = model.__class__(model.config)
    expected.load_state_dict({k.removeprefix("model."): v for k, v in mean.items()})
    assert classifier_macro_f1(expected.eval(), val) == pytest.approx(averaging["val_macro_f1"])
    assert averaging["chosen"] == (averaging["val_macro_f1"] > averaging["best_val_macro_f1"])
    exported = model.state_dict()
    if averaging["chosen"]:
        assert result.val_macro_f1 == averaging["val_macro_f1"]
        assert all(torch.equal(exported[k], v) for k, v in expected.state_dict().items())
    else:
        assert averaging["checkpoint"] is None
        assert result.val_macro_f1 == pytest.approx(averaging["best_val_macro_f1"])
    # the test figure is the exported model's
    test = load_split(Path(tiny_dataset) / "test", None)
    assert classifier_macro_f1(model, test) == pytest.approx(result.test_macro_f1)
    assert read_run(result.run_dir).averaging == averaging


def test_average_top_k_of_one_or_below_zero_is_refused():
    """One checkpoint has nothing to average: 0 (off) or at least 2, named in the error."""
    from pipeline.dataset.config import ConfigError
    from pipeline.training.config import load_train_config

    for value in (1, -2):
        with pytest.raises(ConfigError, match=f"trainer.average_top_k must be 0 .* got {value}"):
            load_train_config(None, [f"trainer.average_top_k={value}"])
