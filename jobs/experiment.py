"""Run a declared experiment (datasets, trainings, Table-1 tables) on Ray, or say where it is.

    python jobs/experiment.py --config configs/experiments/table1-n20.yaml   # rerun to resume
    python jobs/experiment.py --config configs/experiments/table1-n20.yaml --status

Under ``ray job submit -- python jobs/experiment.py ...`` it joins the cluster
(``RAY_ADDRESS``); run plainly it starts an embedded local Ray. With
``--working-dir``, Ray runs the job in a temporary copy of the directory, so
``--root DIR`` names where the experiment's relative paths (its configs, datasets,
runs and tables) are read and written: the checkout, on storage that outlives the
cluster's session (every node's, on a cluster of several). ``--status``
prints every step's state as JSON (done, running with epoch, validation
macro-F1 and ETA, stopped, waiting) from the files alone, without Ray.
Overrides are OmegaConf dot-lists over the experiment config (``name=mine``).
A bad experiment file is one line and exit 2 before anything runs; Ctrl-C
exits 130, SIGTERM 143, and the same command resumes.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from rex.stopping import run_job


def main(argv=None) -> int:
    """Run (or report on) the experiment; exit 2 with one line on a bad experiment file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="experiment config YAML")
    parser.add_argument("overrides", nargs="*", help="OmegaConf dot-list overrides")
    parser.add_argument(
        "--status", action="store_true", help="print every step's state as JSON and exit"
    )
    parser.add_argument(
        "--root",
        help="the folder the experiment's relative paths are read and written under (default: "
        "the current directory); needed under ray job submit --working-dir",
    )
    args = parser.parse_intermixed_args(argv)
    return run_job("experiment", lambda: _run(args))


def _enter_root(args) -> None:
    """Move into ``--root`` (the config path as given from here, if it exists here), or refuse
    to write into Ray's temporary copy of the job's directory."""
    from pipeline.dataset.config import ConfigError
    from pipeline.ray_workdir import ray_working_copy

    if args.root is None:
        copy = ray_working_copy()
        if copy is not None:
            raise ConfigError(
                f"this job runs in Ray's temporary copy of its working directory ({copy}): "
                "its datasets, runs and tables would be lost with the cluster's session; pass "
                "--root with the checkout the job was submitted from (e.g. --root $PWD)"
            )
        return
    root = Path(args.root)
    if not root.is_dir():
        raise ConfigError(f"--root {args.root}: not a directory")
    if Path(args.config).is_file():
        args.config = str(Path(args.config).resolve())
    import pipeline
    from pipeline.dataset.provenance import checkout_commit

    if ray_working_copy(Path(pipeline.__file__).parent) is not None:
        # the code runs from Ray's copy, which has no .git: its commit is the root's, the
        # checkout it was submitted from (records and manifests name it, and tasks get it)
        os.environ.setdefault("REX_COMMIT", checkout_commit(root))
    os.chdir(root)


def _run(args) -> int:
    """Report on the experiment, or run it; its exit status (1: a step failed, said why)."""
    from pipeline.experiment.runner import run_experiment
    from pipeline.experiment.spec import load_experiment
    from pipeline.experiment.status import status_json, status_line

    _enter_root(args)
    plan = load_experiment(args.config, args.overrides)
    if args.status:
        print(status_json(plan))
        return 0
    try:
        status = run_experiment(plan)
    except RuntimeError as exc:
        print(f"experiment: failed: {exc}", file=sys.stderr)
        return 1
    print(status_line(status))
    return 0


if __name__ == "__main__":
    sys.exit(main())
