"""Scheduled retraining: train a candidate on newly arrived shards, promote it only if it is better.

One run:

1. takes a lock (a file lock in the output directory: one retraining per
   model at a time; the registry check of step 5 guards the rest);
2. reads the production model (registry alias ``champion``) and the train
   shards it was trained on (its run's ``trained_on`` tag);
3. with no shard in the train manifest that the champion has not seen, does
   nothing and says so;
4. otherwise trains a candidate on the whole current train split and scores
   candidate and champion on the same fixed validation split (macro-F1, seconds
   per 10K routes, measured in the same run): the choice never sees the test
   split, whose figures stay unbiased for the table;
5. promotes the candidate (alias ``champion``, reason as a version tag) only
   if macro-F1 improves by ``margin`` and it is at most ``max_slowdown`` times
   slower, and only if the champion did not change meanwhile. A crash before
   that step leaves the alias untouched: promotion is the last write.
"""

from __future__ import annotations

import fcntl
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from pipeline.dataset.shards import read_manifest
from pipeline.operations.tracking import CHAMPION, prepare_store, tracking_uri
from pipeline.table1.evaluation import classifier_row, load_split, score_classifier
from pipeline.training.config import TrainConfig
from pipeline.training.train import train
from rex.errors import RexError
from rex.model import load_classifier

ALIAS = CHAMPION


@dataclass(frozen=True)
class RetrainResult:
    """What a retraining run decided, and why."""

    action: str  # "nothing-new", "promoted", "rejected"
    reason: str
    new_shards: list[str]
    candidate_version: str | None = None
    champion_version: str | None = None
    candidate_macro_f1: float | None = None
    champion_macro_f1: float | None = None
    candidate_seconds_per_10k: float | None = None
    champion_seconds_per_10k: float | None = None


class RetrainBusy(RexError):
    """Another retraining of the same model holds the lock."""


def shard_ids(split_dir: Path) -> dict[str, str]:
    """Shard name -> sha256 of a split's manifest (what a model was trained on)."""
    return {name: entry.sha256 for name, entry in read_manifest(split_dir).items()}


def _champion(client, name: str):
    from mlflow.exceptions import MlflowException

    try:
        return client.get_model_version_by_alias(name, ALIAS)
    except MlflowException:
        return None


def _trained_on(client, version) -> dict[str, str]:
    tag = client.get_run(version.run_id).data.tags.get("trained_on")
    return json.loads(tag) if tag else {}


def _champion_model(version, into: Path):
    """The registry version's classifier: its MLflow model, else (older versions) the
    checkpoint its run logged, downloaded into ``into``."""
    from mlflow.artifacts import download_artifacts

    from pipeline.operations.registry import load_registered_classifier

    if str(version.source).startswith("models:/"):
        return load_registered_classifier(f"models:/{version.name}/{version.version}")
    local = download_artifacts(
        run_id=version.run_id, artifact_path="checkpoint/classifier.pt", dst_path=str(into)
    )
    return load_classifier(local)


class _Lock:
    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.handle = open(self.path, "w")
        try:
            fcntl.flock(self.handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.handle.close()
            raise RetrainBusy(f"another retraining holds {self.path}") from None
        self.handle.write(str(os.getpid()))
        self.handle.flush()
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.handle, fcntl.LOCK_UN)
        self.handle.close()


def retrain(
    config: TrainConfig,
    data_dir,
    name: str,
    *,
    margin: float = 0.005,
    max_slowdown: float = 1.5,
    val_limit: int | None = 2000,
) -> RetrainResult:
    """One scheduled retraining of registered model ``name`` on ``data_dir`` (module docstring)."""
    from mlflow.tracking import MlflowClient

    data_dir, output = Path(data_dir), Path(config.output)
    uri = tracking_uri(config.tracking.uri)
    prepare_store(uri, config.tracking.experiment)  # before any client opens a new store
    client = MlflowClient(uri)
    with _Lock(output / "retrain.lock"):
        champion = _champion(client, name)
        seen = _trained_on(client, champion) if champion else {}
        if not (data_dir / "train" / "manifest.json").exists():
            raise RexError(f"{str(data_dir)!r} has no train split (no train/manifest.json)")
        current = shard_ids(data_dir / "train")
        new = sorted(s for s, sha in current.items() if seen.get(s) != sha)
        if not new:
            return RetrainResult(
                "nothing-new",
                f"no train shard arrived since {ALIAS} v{champion.version} was trained"
                if champion
                else "the train split has no shards",
                [],
                champion_version=champion.version if champion else None,
            )
        config.tracking.registered_model = name
        candidate = train(config, data_dir)
        client.set_tag(candidate.run_id, "trained_on", json.dumps(current, sort_keys=True))
        if not (data_dir / "val" / "manifest.json").exists():
            raise RexError(f"{str(data_dir)!r} has no val split to compare the models on")
        val = load_split(data_dir / "val", val_limit)
        ours, _ = classifier_row(candidate.run_dir, val, "val")
        verdict = {
            "new_shards": new,
            "candidate_version": candidate.model_version,
            "candidate_macro_f1": ours.macro_f1,
            "candidate_seconds_per_10k": ours.seconds_per_10k,
        }
        if champion is None:
            action, reason = "promoted", "no champion yet"
        else:
            theirs, _ = score_classifier(
                _champion_model(champion, output / f"champion-v{champion.version}"),
                f"{ALIAS} v{champion.version}",
                val,
                "val",
            )
            verdict.update(
                champion_version=champion.version,
                champion_macro_f1=theirs.macro_f1,
                champion_seconds_per_10k=theirs.seconds_per_10k,
            )
            gain = ours.macro_f1 - theirs.macro_f1
            slowdown = ours.seconds_per_10k / theirs.seconds_per_10k
            if gain < margin:
                action, reason = "rejected", f"macro-F1 {gain:+.4f} vs {ALIAS}, needs +{margin}"
            elif slowdown > max_slowdown:
                action, reason = (
                    "rejected",
                    f"{slowdown:.2f}x slower than {ALIAS} (max {max_slowdown})",
                )
            else:
                action, reason = "promoted", f"macro-F1 {gain:+.4f}, time x{slowdown:.2f}"
        if action == "promoted":
            latest = _champion(client, name)
            before = champion.version if champion else None
            now = latest.version if latest else None
            # a first version becomes the champion as it is registered (register_model)
            if now != before and not (before is None and now == candidate.model_version):
                action, reason = "rejected", "the champion changed during this run"
            else:
                client.set_registered_model_alias(name, ALIAS, candidate.model_version)
        client.set_model_version_tag(name, candidate.model_version, f"{action}_reason", reason)
        return RetrainResult(action, reason, **verdict)


def result_json(result: RetrainResult) -> str:
    """The result as one JSON line."""
    return json.dumps(asdict(result))
