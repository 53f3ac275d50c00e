"""Training config: the hardware checks made before a run reads any data."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from pipeline.training import config as train_config  # noqa: E402
from pipeline.training.config import (  # noqa: E402
    SlowPrecisionWarning,
    bf16_hint,
    cpu_has_native_bf16,
    load_train_config,
)


def test_bf16_on_a_cpu_without_native_bf16_is_warned_about_with_the_fix():
    """The hint names the precision asked for and the fp32 setting to use instead."""
    hint = bf16_hint("bf16-mixed", on_cpu=True, native_bf16=False)
    assert "trainer.precision='bf16-mixed'" in hint
    assert "trainer.precision=32-true" in hint
    assert "bf16-true" in bf16_hint("bf16-true", on_cpu=True, native_bf16=False)


@pytest.mark.parametrize(
    ("precision", "on_cpu", "native"),
    [
        ("bf16-mixed", True, True),  # AMX or AVX-512 BF16: fast
        ("bf16-mixed", False, False),  # a GPU trains it
        ("bf16-mixed", True, None),  # torch cannot say: no guess
        ("32-true", True, False),
        ("16-mixed", True, False),
    ],
)
def test_no_hint_where_bf16_is_native_off_the_cpu_unknown_or_not_asked_for(
    precision, on_cpu, native
):
    """Only bf16 on a CPU known to lack it is warned about."""
    assert bf16_hint(precision, on_cpu, native) is None


def _cpu_flags() -> set[str]:
    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.exists():
        pytest.skip("no /proc/cpuinfo")
    for line in cpuinfo.read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    pytest.skip("/proc/cpuinfo lists no flags")


def test_native_bf16_is_read_from_torch_in_agreement_with_the_cpu_flags():
    """AMX or AVX-512 BF16 means native bf16; a CPU without AVX-512 has none."""
    flags, native = _cpu_flags(), cpu_has_native_bf16()
    if {"amx_bf16", "avx512_bf16"} & flags:
        assert native is True
    elif not any(flag.startswith("avx512") for flag in flags):
        assert native is False
    else:
        pytest.skip("AVX-512 without its bf16 instructions: torch's answer depends on the subsets")


def test_check_hardware_warns_for_bf16_on_a_cpu_without_it(monkeypatch):
    """A bf16 run on such a CPU warns once before training; on a native CPU it does not."""
    config = load_train_config(None, ["trainer.accelerator=cpu", "trainer.precision=bf16-mixed"])
    monkeypatch.setattr(train_config, "cpu_has_native_bf16", lambda: False)
    with pytest.warns(SlowPrecisionWarning, match="emulated"):
        config.check_hardware()
    monkeypatch.setattr(train_config, "cpu_has_native_bf16", lambda: True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SlowPrecisionWarning)
        config.check_hardware()
