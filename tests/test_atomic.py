"""Atomic writes: the old file or the whole new one, never a part, no temporary left."""

from __future__ import annotations

import pytest

from rex.atomic import atomic_file, write_atomic


def test_a_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    """A write replaces the file whole and leaves no temporary file."""
    target = tmp_path / "deep" / "table.md"
    write_atomic(target, "old\n")
    write_atomic(target, "new\n")
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.md"]


def test_a_failure_mid_write_keeps_the_old_file(tmp_path):
    """An interrupted write keeps the old file."""
    target = tmp_path / "weights.bin"
    write_atomic(target, b"old")
    with pytest.raises(KeyboardInterrupt), atomic_file(target, "wb") as handle:
        handle.write(b"half of the new")
        raise KeyboardInterrupt  # Ctrl-C in the middle
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["weights.bin"]


def test_an_unknown_mode_is_named():
    """A file mode other than write is refused by name."""
    with pytest.raises(ValueError, match="mode 'a'"), atomic_file("x", "a"):
        pass
