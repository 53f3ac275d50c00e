"""The manual builds strictly (no broken link, page or API reference) and the README links only to what exists."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_build_strictly(tmp_path):
    """``mkdocs build --strict`` succeeds: every page, link and ``:::`` API reference resolves."""
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "load_experiment" in api and "make_annotator" in api  # docstrings were rendered


def test_readme_links_point_to_files_of_the_repository():
    """Every relative link and image of the README names a file that exists."""
    text = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)#]+)\)", text)
    assert targets
    for target in targets:
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target


def test_nothing_in_the_repository_points_outside_it():
    """No tracked file names documents outside the repository."""
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    offenders = []
    for name in tracked:
        if name.startswith(".ci/") or name == "tests/test_docs.py":
            continue  # CI uses the machine's loopback tool; this test names the patterns
        path = ROOT / name
        if path.suffix not in {".py", ".md", ".yaml", ".yml", ".toml", ".txt"}:
            continue
        text = path.read_text(errors="replace")
        if "../shared" in text or "DESIGN.md" in text or "facts §" in text:
            offenders.append(name)
    assert offenders == []
