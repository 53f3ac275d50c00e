"""Typed dataset configs: OmegaConf YAML backed by dataclasses.

A wrong key or a value of the wrong type fails at load time with a message
that names it; command-line overrides use OmegaConf's dot-list form
(``splits.train=2000 output=/data/tsptw20``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import MISSING, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rex.annotate import ANNOTATORS, KEPT_RULES, make_annotator
from rex.errors import RexError, check_choice
from rex.problems.base import check_size
from rex.problems.compared import CLASS_NAMES, PCTSPTW_COMPARED
from rex.solvers import SOLVERS


class ConfigError(RexError):
    """A dataset config that cannot be used; names the key."""


#: the splits of a dataset in the order they are made; ``cf`` is drawn from ``test``
SPLIT_NAMES = ("train", "val", "test", "cf")
ACTUAL_SPLITS = SPLIT_NAMES[:3]


@dataclass
class Splits:
    """Instances per split; ``cf`` counterfactual samples are made from the test split."""

    train: int = 1000
    val: int = 100
    test: int = 100
    cf: int = 100


DETERMINISTIC_ORTOOLS = {"time_limit": None, "solution_limit": 500}


@dataclass
class SolverConfig:
    """The route solver and its options (deterministic limits for datasets)."""

    name: str = "ortools"
    # empty by default: YAML options merge key by key into these, so defaults here would
    # leak one solver's options into another's (``check`` fills OR-Tools' own)
    options: dict[str, Any] = field(default_factory=dict)

    def check(self, key: str) -> None:
        """Datasets must be reproducible: refuse a solver stopped by the clock."""
        if self.name == "ortools":  # deterministic unless a clock limit is asked for explicitly
            self.options = {**DETERMINISTIC_ORTOOLS, **self.options}
        if self.name == "ortools" and (
            self.options.get("time_limit", 5.0) is not None
            or not self.options.get("solution_limit")
        ):
            raise ConfigError(
                f"{key}: ortools needs options time_limit: null and a solution_limit in a "
                f"dataset (a clock limit makes shards differ run to run), got {dict(self.options)}"
            )


@dataclass
class AuditConfig:
    """Exact re-labelling of a sample of every split, reported in the card and the manifest.

    ``fraction`` of the routes of every ``shard_stride``-th shard of a split
    (shards 0, k, 2k, ...; every shard when 1), and together at least
    ``min_routes`` per split, are labelled by ``annotator`` too; the job fails
    when the dataset's labels agree with them on fewer than ``min_agreement``
    of the edges. ``goal`` (default: ``min_agreement``) is the agreement the
    labels are meant to reach where the gate is set below it on purpose: the card
    says whether it was met, with ``goal_note`` (why the gate stands lower). Neither
    changes a shard, so neither is part of the config's hash.
    """

    annotator: str = "exact"
    fraction: float = 0.01
    min_routes: int = 200
    min_agreement: float = 0.995
    # a training split of 1,280 shards audits 1,280 routes at 1 route per shard; a stride
    # thins that where the labels' agreement has room above min_agreement (added later: 1
    # leaves every earlier config's hash as it was)
    shard_stride: int = 1
    goal: float | None = None
    goal_note: str = ""


@dataclass
class CounterfactualConfig:
    """How the CF split is made.

    ``skipping``: ``keep`` stores best-effort counterfactuals that can no longer
    visit every customer (labelled on the customers they visit, the skipped
    ones stored with the sample); ``reject`` draws again instead (only
    all-customer counterfactuals). ``solver`` completes the counterfactual
    route; the route solver when null.
    """

    skipping: str = "keep"
    solver: SolverConfig | None = None


SKIPPING = ("keep", "reject")


@dataclass
class DataConfig:
    """A dataset: problem, size, splits, seed, solvers, shard size, output directory."""

    problem: str = MISSING
    customers: int = 20
    splits: Splits = field(default_factory=Splits)
    seed: int = 1234
    route_solver: SolverConfig = field(default_factory=SolverConfig)
    annotator: str = "exact"
    # the annotator's solver options (rex.annotate.make_annotator), e.g. LKH's contract_prefix
    annotator_options: dict[str, Any] = field(default_factory=dict)
    # the CVRP kept set of the labels (rex.annotate.kept_nodes): "unserved" (rex's) or
    # "reference" (the reference code's, to compare with the paper's CVRP task)
    cvrp_kept: str = "unserved"
    # PCTSPTW's second compared problem (rex.annotate.comparison): "tsptw" (the paper's text)
    # or "pctsp" (the reference code's, to compare with the paper's PCTSPTW figures)
    pctsptw_compared: str = "tsptw"
    audit: AuditConfig = field(default_factory=AuditConfig)
    counterfactual: CounterfactualConfig = field(default_factory=CounterfactualConfig)
    shard_size: int = 100
    output: str = "data/dataset"

    def check(self) -> DataConfig:
        """Raise :class:`ConfigError` for values the schema's types cannot catch."""
        check_choice(self.problem, sorted(CLASS_NAMES), "problem=", ConfigError)
        if self.customers < 1:
            raise ConfigError(f"customers={self.customers}: expected a positive integer")
        try:  # the size every instance would have: refused before any worker allocates one
            check_size(self.customers + 1)
        except RexError as exc:
            raise ConfigError(f"customers={self.customers}: {exc}") from None
        for name in SPLIT_NAMES:
            if getattr(self.splits, name) < 0:
                raise ConfigError(f"splits.{name}={getattr(self.splits, name)}: expected >= 0")
        if self.splits.cf > self.splits.test:
            raise ConfigError(f"splits.cf={self.splits.cf}: at most splits.test={self.splits.test}")
        check_choice(self.route_solver.name, sorted(SOLVERS), "route_solver.name=", ConfigError)
        self.route_solver.check("route_solver")
        check_choice(self.annotator, ANNOTATORS, "annotator=", ConfigError)
        try:
            make_annotator(self.annotator, **self.annotator_options)
        except (TypeError, RexError) as exc:
            raise ConfigError(
                f"annotator_options={dict(self.annotator_options)}: not options of the "
                f"{self.annotator} annotator ({exc})"
            ) from None
        check_choice(self.cvrp_kept, KEPT_RULES, "cvrp_kept=", ConfigError)
        check_choice(self.pctsptw_compared, PCTSPTW_COMPARED, "pctsptw_compared=", ConfigError)
        check_choice(self.audit.annotator, ANNOTATORS, "audit.annotator=", ConfigError)
        if not 0.0 <= self.audit.fraction <= 1.0:
            raise ConfigError(f"audit.fraction={self.audit.fraction}: expected a share in [0, 1]")
        if self.audit.min_routes < 0:
            raise ConfigError(f"audit.min_routes={self.audit.min_routes}: expected >= 0")
        if self.audit.shard_stride < 1:
            raise ConfigError(
                f"audit.shard_stride={self.audit.shard_stride}: expected a positive integer"
            )
        if not 0.0 <= self.audit.min_agreement <= 1.0:
            raise ConfigError(
                f"audit.min_agreement={self.audit.min_agreement}: expected a share in [0, 1]"
            )
        goal = self.audit.goal
        if goal is not None and not self.audit.min_agreement <= goal <= 1.0:
            raise ConfigError(
                f"audit.goal={goal}: expected a share in [audit.min_agreement, 1] = "
                f"[{self.audit.min_agreement}, 1] (the gate stands at or below the goal)"
            )
        if goal is not None and goal > self.audit.min_agreement and not self.audit.goal_note:
            raise ConfigError(
                f"audit.goal={goal} stands above audit.min_agreement="
                f"{self.audit.min_agreement}: say why in audit.goal_note (the card prints it)"
            )
        check_choice(
            self.counterfactual.skipping, SKIPPING, "counterfactual.skipping=", ConfigError
        )
        cf_solver = self.counterfactual.solver
        if cf_solver is not None:
            check_choice(
                cf_solver.name, sorted(SOLVERS), "counterfactual.solver.name=", ConfigError
            )
            cf_solver.check("counterfactual.solver")
        if self.shard_size < 1:
            raise ConfigError(f"shard_size={self.shard_size}: expected a positive integer")
        return self

    def hash(self) -> str:
        """Hash of everything that determines the data (not the output location)."""
        data = OmegaConf.to_container(OmegaConf.structured(self), resolve=True)
        data.pop("output")
        # label rules added after datasets were made: their defaults leave those hashes (and
        # resumes) as they were
        for key, default in (
            ("cvrp_kept", "unserved"),
            ("pctsptw_compared", "tsptw"),
            ("annotator_options", {}),
        ):
            if data[key] == default:
                data.pop(key)
        if data["audit"]["shard_stride"] == 1:
            data["audit"].pop("shard_stride")
        for key in ("goal", "goal_note"):  # what the card says, not what a shard holds
            data["audit"].pop(key)
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def split_key_values(words: list[str]) -> tuple[list[str], list[str]]:
    """``(plain words, KEY=VALUE words)`` of ``words``, each in the order given.

    A job's ``nargs="*"`` option swallows the overrides written after it
    (``--annotators lkh exact baseline_limit=500``): this gives them back.
    """
    return [w for w in words if "=" not in w], [w for w in words if "=" in w]


def key_values(pairs: list[str], allowed: tuple[str, ...]) -> dict[str, str]:
    """``KEY=VALUE`` arguments as a dict; a pair without ``=`` or with another key is refused."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or key not in allowed:
            names = [f"{k}=" for k in allowed]
            expected = f"{', '.join(names[:-1])} or {names[-1]}" if len(names) > 1 else names[0]
            raise RexError(f"bad override {pair!r}: expected {expected}")
        out[key] = value
    return out


def load_structured(schema, path, overrides, what: str):
    """Merge ``schema`` defaults, a YAML file and dot-list overrides into a ``schema`` object.

    A wrong key or type raises ``ConfigError`` naming the key and the ``what`` config.
    """
    try:
        layers = [OmegaConf.structured(schema)]
        if path is not None:
            if not Path(path).is_file():
                raise ConfigError(f"config file {str(path)!r} does not exist")
            layers.append(OmegaConf.load(path))
        if overrides:
            layers.append(OmegaConf.from_dotlist(list(overrides)))
        return OmegaConf.to_object(OmegaConf.merge(*layers))
    except OmegaConfBaseException as exc:
        message = str(exc).splitlines()[0]
        key = getattr(exc, "full_key", None)
        raise ConfigError(f"bad {what} config{f' key {key!r}' if key else ''}: {message}") from None


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> DataConfig:
    """Load a dataset config (embedded defaults when ``path`` is None) and apply dot-list overrides."""
    config: DataConfig = load_structured(DataConfig, path, overrides, "dataset")
    return config.check()


#: the config a dataset job was given, kept in its output directory from the job's first start
SAVED_CONFIG = "config.yaml"


def save_config(config: DataConfig) -> Path:
    """Write ``config`` to ``<output>/config.yaml`` (atomically), so that the directory alone
    says what it is being made of (``rex data progress DIR``)."""
    from rex.atomic import atomic_file

    path = Path(config.output) / SAVED_CONFIG
    with atomic_file(path) as handle:
        handle.write(OmegaConf.to_yaml(OmegaConf.structured(config)))
    return path


def saved_config(directory: str | Path) -> DataConfig:
    """The config a dataset directory is made of (:func:`save_config`), its output set to
    ``directory`` (the folder may have moved since).

    Raises
    ------
    ConfigError
        ``directory`` holds no ``config.yaml`` (not a dataset, or one whose job started
        before jobs recorded their config), or one that no longer loads.
    """
    path = Path(directory) / SAVED_CONFIG
    if not path.is_file():
        what = "is not a directory" if not Path(directory).is_dir() else f"has no {SAVED_CONFIG}"
        raise ConfigError(
            f"{str(directory)!r} {what}: expected a dataset directory, where the dataset job "
            f"writes its config ({SAVED_CONFIG}) at every start (one made by an older job has "
            "none: give --config C and the job's overrides instead)"
        )
    return load_config(path, [f"output={directory}"])
