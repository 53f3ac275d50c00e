"""Ship a trained classifier with the repository, and check a shipped one against its row.

:func:`ship` copies a finished run's classifier into ``models/<table>/<variant>/``
in half precision when that keeps its test macro-F1 within
:data:`FP16_TOLERANCE` (float32 otherwise), with ``model.json`` (the dataset
config it was trained and scored on, its data version, the training recipe,
its Table-1 figure and the macro-F1 and sha256 of each of the first test shards) and
a model card (:mod:`pipeline.operations.model_card`). :func:`check` regenerates the
test split, or its first ``k`` shards (datasets are pure functions of config, split and
index), scores the shipped classifier and compares: each shard's macro-F1 equal to the
recorded one, the whole split's within :data:`FULL_TOLERANCE` of the row. A regenerated
shard whose sha256 is not the recorded one is named: there the machine made other
data from the same config, and a figure that differs says nothing of the model.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from omegaconf import OmegaConf

from pipeline.dataset.config import DataConfig
from pipeline.dataset.samples import ShardTools, make_shard, save_shard, shard_count
from pipeline.dataset.shards import iter_dataset, read_manifest, shard_name
from pipeline.operations.model_card import model_card, training_summary
from pipeline.operations.shipped import MODEL_JSON
from pipeline.table1.evaluation import classifier_macro_f1
from pipeline.training.run_record import read_run
from rex.atomic import atomic_file, write_atomic
from rex.errors import RexError
from rex.model import load_classifier, save_classifier
from rex.model.classifier import weights_digest

FP16_TOLERANCE = 0.0005  # 0.05 pp of macro-F1: fp16 weights ship only within it
FULL_TOLERANCE = 0.0005  # the whole test split against the row
SHARD_TOLERANCE = 1e-9  # a shard's figure is recomputed on the same bytes: equal


@dataclass(frozen=True)
class ShippedModel:
    """What ``model.json`` says of a shipped classifier."""

    name: str
    problem: str
    customers: int
    dataset: dict  # the dataset config (as given to the dataset job, output left out)
    data_version: int | None
    weights: str  # "float16" or "float32"
    test_macro_f1: float  # on the whole test split, as the row reports it
    shard_macro_f1: dict  # the first test shards' macro-F1, by shard name
    run_id: str
    train_routes: int | None
    epochs: int
    recipe: dict  # the resolved training config
    # the first test shards' sha256, by shard name: a check tells data that regenerates
    # differently on its machine from a model that scores differently (empty: not recorded)
    shard_sha256: dict = field(default_factory=dict)
    # what the run's record says of its training (precision, hardware, time, per-class F1,
    # training against validation at the kept epoch): the card's figures beyond the recipe
    training: dict = field(default_factory=dict)


def _half(path: Path, out: Path, trained_customers: int) -> None:
    saved = torch.load(path, map_location="cpu", weights_only=True)
    saved.setdefault("trained_customers", trained_customers)  # runs before it was recorded
    saved["state_dict"] = {
        k: v.half() if v.is_floating_point() else v for k, v in saved["state_dict"].items()
    }
    saved["digest"] = weights_digest(saved["state_dict"])
    with atomic_file(out, "wb") as handle:
        torch.save(saved, handle)


def ship(run_dir, data_config: DataConfig, out, *, shards: int = 2, name: str | None = None):
    """Ship the classifier of finished run ``run_dir`` (trained on ``data_config``'s dataset).

    Parameters
    ----------
    run_dir
        A finished training run (its ``classifier.pt`` and ``run.json``).
    data_config : DataConfig
        The dataset it was trained and scored on (its test split must be on disk).
    out
        The model's folder (``models/<table>/<variant>``).
    shards : int
        How many first test shards get a recorded figure (what a quick check regenerates).
    """
    run = read_run(run_dir)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    test_dir = Path(data_config.output) / "test"
    samples = list(iter_dataset(test_dir, checked=True))
    if not samples:
        raise RexError(f"{test_dir} holds no test samples to score the shipped model on")
    full = load_classifier(run.classifier)
    reference = classifier_macro_f1(full, samples)
    _half(Path(run.classifier), out / "classifier.pt", run.customers)
    half = load_classifier(out / "classifier.pt")
    weights = "float16"
    shipped_f1 = classifier_macro_f1(half, samples)
    if abs(shipped_f1 - reference) > FP16_TOLERANCE:  # half precision changed the row
        save_classifier(full, out / "classifier.pt", trained_customers=run.customers)
        weights, shipped_f1 = "float32", reference
    model = load_classifier(out / "classifier.pt")
    per_shard, hashes = {}, {}
    manifest = read_manifest(test_dir)
    for index in range(min(shards, shard_count(data_config, "test"))):
        part = list(iter_dataset_shard(test_dir, index))
        per_shard[shard_name(index)] = classifier_macro_f1(model, part)
        hashes[shard_name(index)] = manifest[shard_name(index)].sha256
    dataset = OmegaConf.to_container(OmegaConf.structured(data_config))
    dataset.pop("output")
    from pipeline.dataset.shards import dataset_version

    recipe_path = Path(run_dir) / "config.yaml"
    record = ShippedModel(
        name=name or f"{out.parent.name}/{out.name}",
        problem=run.problem,
        customers=run.customers,
        dataset=dataset,
        data_version=dataset_version(data_config.output),
        weights=weights,
        test_macro_f1=shipped_f1,
        shard_macro_f1=per_shard,
        run_id=run.run_id,
        train_routes=run.train_routes,
        epochs=run.epochs,
        recipe=OmegaConf.to_container(OmegaConf.load(recipe_path)) if recipe_path.exists() else {},
        shard_sha256=hashes,
        training=training_summary(run_dir),
    )
    # model.json last: its presence (with the run id) is what says the model is shipped
    write_atomic(out / "README.md", model_card(record))
    write_atomic(out / MODEL_JSON, json.dumps(asdict(record), indent=1) + "\n")
    return record


def iter_dataset_shard(split_dir: Path, index: int):
    """The samples of shard ``index`` of a split, checked against its manifest."""
    from pipeline.dataset.shards import iter_checked_shard, read_manifest

    entry = read_manifest(split_dir)[shard_name(index)]
    return iter_checked_shard(split_dir / shard_name(index), entry)


@dataclass(frozen=True)
class CheckResult:
    """A check's figures: recomputed against recorded, and whether they agree."""

    name: str
    compared: dict  # shard name (or "test") -> (recorded, recomputed)
    ok: bool
    # regenerated test shards whose bytes differ from those the model was scored on: where
    # their figures differ, the data made on this machine differs, not the model
    data_differs: tuple[str, ...] = ()


def check(
    model: str | Path, *, shards: int | None = 2, data_dir=None, progress=None
) -> CheckResult:
    """Regenerate the shipped model's test split (its first ``shards``; None: all), score, compare.

    ``model``: a shipped name (``tsptw20/ec_ce``) or the folder it already resolved to.
    ``data_dir``: where the regenerated shards go (a temporary folder by default; an
    existing dataset of the same config there is read, not remade).
    """
    from rex.model.shipped import shipped_dir

    folder = model if isinstance(model, Path) else shipped_dir(model)
    record = ShippedModel(**json.loads((folder / MODEL_JSON).read_text()))
    from pipeline.dataset.provenance import DATA_VERSION

    if record.data_version is not None and record.data_version != DATA_VERSION:
        raise RexError(
            f"{record.name} was scored on data version {record.data_version}; this code makes "
            f"data version {DATA_VERSION}, so its test split cannot be regenerated as it was"
        )
    model = load_classifier(folder / "classifier.pt")
    with tempfile.TemporaryDirectory(prefix="rex-check-") as scratch:
        output = Path(data_dir) if data_dir else Path(scratch) / "data"
        dataset = {**record.dataset, "output": str(output)}
        config: DataConfig = OmegaConf.to_object(
            OmegaConf.merge(OmegaConf.structured(DataConfig), dataset)
        ).check()
        total = shard_count(config, "test")
        count = total if shards is None else min(shards, total)
        tools = None
        compared = {}
        parts = []
        for index in range(count):
            if not (output / "test" / shard_name(index)).exists():
                tools = tools or ShardTools.for_config(config)
                save_shard(config, make_shard(config, "test", index, tools))
            part = list(iter_dataset_shard(output / "test", index))
            parts += part
            key = shard_name(index)
            if key in record.shard_macro_f1:
                compared[key] = (record.shard_macro_f1[key], classifier_macro_f1(model, part))
            if progress is not None:
                print(f"  test shard {index + 1}/{count} ready", file=progress, flush=True)
        if count == total:
            compared["test"] = (record.test_macro_f1, classifier_macro_f1(model, parts))
        made = read_manifest(output / "test")  # once, every regenerated shard in it
        differs = tuple(
            key
            for key in map(shard_name, range(count))
            if record.shard_sha256.get(key) and made[key].sha256 != record.shard_sha256[key]
        )
    ok = all(
        abs(a - b) <= (FULL_TOLERANCE if key == "test" else SHARD_TOLERANCE)
        for key, (a, b) in compared.items()
    )
    if not compared:
        raise RexError(f"{record.name} records no figure for the first {count} test shard(s)")
    return CheckResult(record.name, compared, ok, differs)
