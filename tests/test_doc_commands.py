"""The ``rex`` command lines of the README, the docs and models/README run as written."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = ["README.md", "models/README.md", *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]  # fmt: skip

#: what marks a line as a pattern to fill in, or one that needs what the repository does not
#: hold (a user's file, a made dataset) or does not end (a server)
PLACEHOLDERS = ("...", "[", "DATASET_DIR", "RUN_DIR", "data/", "X-n101-k25", "rex app")


def command_lines(document: str) -> list[list[str]]:
    """The ``rex ...`` lines of ``document``'s bash blocks that run as they stand, as argv."""
    text = (ROOT / document).read_text()
    lines = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.strip()
            if line.startswith("rex ") and not any(p in line for p in PLACEHOLDERS):
                lines.append(shlex.split(line, comments=True))
    return lines


def test_the_documents_hold_runnable_command_lines():
    """The collector finds the README's own examples (so the test below checks something)."""
    readme = [" ".join(argv) for argv in command_lines("README.md")]
    assert any(line.startswith("rex explain --demo kyoto") for line in readme)
    assert any(line.startswith("rex annotate --problem tsptw") for line in readme)


@pytest.mark.slow
@pytest.mark.parametrize(
    "document", [d for d in DOCUMENTS if command_lines(d)], ids=lambda d: d.replace("/", "_")
)
def test_every_rex_command_line_of_a_document_runs(document, tmp_path):
    """Each runnable ``rex`` line of the document exits 0, in order, in one folder (a file one
    line writes, the next may read)."""
    rex = Path(sys.executable).with_name("rex")
    for argv in command_lines(document):
        done = subprocess.run(
            [str(rex), *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, f"{document}: {shlex.join(argv)}\n{done.stderr[-2000:]}"
