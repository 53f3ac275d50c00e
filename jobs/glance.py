"""Rewrite the README's results at a glance from the committed Table-1 tables.

    python jobs/glance.py            # rewrite README.md's block between its markers
    python jobs/glance.py --check    # exit 1 when the README differs from the tables

Each cell is the actual-route macro-F1 of a row of ``results/table1/<problem><N>/table1.md``
with the paper's figure beside it; a size appears once one of its tables exists.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rex.stopping import run_job


def main(argv=None) -> int:
    """Rewrite (or check) the README's glance block; 2 with one line when it has no markers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readme", default="README.md", help="the README to rewrite")
    parser.add_argument("--results", default="results/table1", help="the Table-1 tables' folder")
    parser.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 when the README is stale"
    )
    args = parser.parse_args(argv)
    return run_job("glance", lambda: _run(args))


def _run(args) -> int:
    """Rewrite the block, or compare it; the exit status."""
    from pipeline.table1.glance import glance_readme, rewrite_readme

    if not args.check:
        changed = rewrite_readme(args.readme, args.results)
        print(f"{args.readme}: {'rewritten' if changed else 'already current'}", file=sys.stderr)
        return 0
    text = Path(args.readme).read_text()
    if glance_readme(text, args.results, args.readme) != text:
        print(f"{args.readme}: stale; run python jobs/glance.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
