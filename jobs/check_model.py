"""Check a shipped classifier against its Table-1 row, by regenerating its test split.

    python jobs/check_model.py --model tsptw20/ec_ce --shards 2   # minutes
    python jobs/check_model.py --model tsptw20/ec_ce --all        # the whole test split

Datasets are pure functions of config, split and index, so the first ``k`` test
shards are made again exactly as the model was scored on them; each shard's
macro-F1 must equal the recorded one, the whole split's must be within 0.05 pp
of the row. Exit 0 when they agree, 1 when not (the figures printed), 2 on bad
input (an unknown model name, another data version).
"""

from __future__ import annotations

import argparse
import json
import sys

from rex.errors import RexError
from rex.stopping import run_job


def main(argv=None) -> int:
    """Run the check; print the recorded and recomputed figures as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="shipped model name (tsptw20/ec_ce)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--shards", type=int, default=2, help="first test shards to regenerate")
    which.add_argument("--all", action="store_true", help="regenerate the whole test split")
    parser.add_argument("--data", help="where the regenerated shards go (default: a temp dir)")
    args = parser.parse_args(argv)
    return run_job("check_model", lambda: _check(args), on_stop="rerun the same command")


def _check(args) -> int:
    from rex.model.shipped import shipped_dir

    if not args.all and args.shards < 1:
        raise RexError(f"--shards {args.shards}: expected at least 1")
    folder = shipped_dir(args.model)  # an unknown name is said before torch's import (seconds)
    from pipeline.operations.shipping import check

    result = check(
        folder, shards=None if args.all else args.shards, data_dir=args.data,
        progress=sys.stderr,
    )  # fmt: skip
    print(
        json.dumps(
            {
                "model": result.name,
                "ok": result.ok,
                "macro_f1": {
                    key: {"recorded": a, "recomputed": b} for key, (a, b) in result.compared.items()
                },
                "data_differs": list(result.data_differs),
            }
        )
    )
    if not result.ok:
        print(
            f"check_model: {result.name} does not reproduce its recorded figures", file=sys.stderr
        )
    if result.data_differs:
        print(
            f"check_model: test shard(s) {', '.join(result.data_differs)} regenerated here differ "
            f"from the bytes {result.name} was scored on: this machine makes other data from the "
            "same config (solver arithmetic), so differing figures there say nothing of the model",
            file=sys.stderr,
        )
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
