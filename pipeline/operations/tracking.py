"""Where MLflow runs go, and the few MLflow calls the jobs share.

Default store: a SQLite file ``mlruns/mlflow.db`` under the current directory
with artifacts next to it in ``mlruns/artifacts`` (MLflow would otherwise drop
them into ``./mlruns`` of whatever directory a job ran in). A tracking URI
from the config or ``MLFLOW_TRACKING_URI`` sends everything to that store or
server instead; a server stores artifacts where its
``--artifacts-destination`` says.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

LOCAL_STORE = Path("mlruns")


def tracking_uri(configured: str | None = None, *, create: bool = True) -> str:
    """The configured URI, else ``$MLFLOW_TRACKING_URI``, else the local SQLite store.

    With ``create=False`` (readers such as ``rex report``) a store that does not
    exist yet is an error, and nothing is written.
    """
    from rex.errors import RexError

    if configured:
        uri = configured
    elif os.environ.get("MLFLOW_TRACKING_URI"):
        uri = os.environ["MLFLOW_TRACKING_URI"]
    else:
        if create:
            LOCAL_STORE.mkdir(parents=True, exist_ok=True)
        uri = f"sqlite:///{(LOCAL_STORE / 'mlflow.db').resolve()}"
    if (
        not create
        and uri.startswith("sqlite:///")
        and not Path(uri.removeprefix("sqlite:///")).is_file()
    ):
        raise RexError(
            f"no MLflow store at {uri} (nothing has been tracked there): run from the "
            "directory that holds mlruns/, or name the store (MLFLOW_TRACKING_URI, or the "
            "command's --tracking)"
        )
    return uri


def artifact_location(uri: str, experiment: str) -> str | None:
    """Artifact root for a new experiment: next to a local SQLite store, else the server's."""
    if uri.startswith("sqlite:///"):
        database = Path(uri.removeprefix("sqlite:///"))
        return (database.parent / "artifacts" / experiment).resolve().as_uri()
    return None


def experiment_id(client, name: str, uri: str) -> str:
    """The id of experiment ``name``, created (with its artifact root) when missing."""
    found = client.get_experiment_by_name(name)
    if found is not None:
        return found.experiment_id
    return client.create_experiment(name, artifact_location=artifact_location(uri, name))


def prepare_store(uri: str, experiment: str) -> str:
    """Make ``uri`` ready for ``experiment`` and return the experiment's id.

    Parameters
    ----------
    uri
        Tracking URI (:func:`tracking_uri`).
    experiment
        Experiment name, created (with its artifact root) when missing.

    Notes
    -----
    Jobs started together on a new SQLite store would each create its tables
    (MLflow fails the second with "table experiments already exists") or each
    create the experiment. A lock file beside the database lets the first do
    both while the others wait, then find them.
    """
    from mlflow.tracking import MlflowClient

    with _store_lock(uri):
        return experiment_id(MlflowClient(uri), experiment, uri)


@contextlib.contextmanager
def _store_lock(uri: str):
    """An exclusive lock on ``<database>.lock`` for a SQLite store; nothing for a server."""
    if not uri.startswith("sqlite:///"):
        yield
        return
    lock = Path(uri.removeprefix("sqlite:///") + ".lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)  # blocks: store creation takes a second or two
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


#: the registry alias of the production model (moved by retraining, pipeline/operations/retrain.py)
CHAMPION = "champion"


def register_model(
    client, name: str, run_id: str, model_uri: str, model_id: str | None = None
) -> str:
    """Register a logged MLflow model (``model_uri``) as a new version of ``name``; its version.

    A model without a ``champion`` alias gets it on this version, so ``models:/NAME@champion``
    works after the first training; later versions leave it to retraining's promotion.
    """
    from mlflow.exceptions import MlflowException

    try:
        client.create_registered_model(name)
    except MlflowException as exc:
        if "already exists" not in str(exc) and "RESOURCE_ALREADY_EXISTS" not in str(exc):
            raise
    version = client.create_model_version(
        name, source=model_uri, run_id=run_id, model_id=model_id
    ).version
    try:
        client.get_model_version_by_alias(name, CHAMPION)
    except MlflowException:  # the model's first version is its champion until one beats it
        client.set_registered_model_alias(name, CHAMPION, version)
    return version


def ui_hint(uri: str) -> str:
    """How to open the MLflow UI on ``uri``."""
    if uri.startswith(("http://", "https://")):
        return f"open {uri} in a browser"
    return f"mlflow ui --backend-store-uri {uri} --host 127.0.0.1 --port 5000"


def check_tracking(uri: str, timeout: float = 5.0) -> None:
    """Fail fast, naming the URI, when a tracking server does not answer or is not MLflow.

    Local stores pass. A server must answer MLflow's REST API within ``timeout``
    seconds; anything else (a refused connection, a web server of another kind)
    is a :class:`~rex.errors.RexError` before any run is created or written.
    """
    if not uri.startswith(("http://", "https://")):
        return
    import json as _json
    import urllib.error
    import urllib.request

    from rex.errors import RexError

    probe = f"{uri.rstrip('/')}/api/2.0/mlflow/experiments/search?max_results=1"
    try:
        with urllib.request.urlopen(probe, timeout=timeout) as answer:
            body = answer.read(65536)
        _json.loads(body)
    except urllib.error.HTTPError as exc:
        if exc.code in (401, 403):
            return  # an MLflow server behind authentication: the client's credentials decide
        raise RexError(
            f"{uri} answers HTTP but not as an MLflow tracking server (HTTP {exc.code} on its "
            "REST API); point tracking.uri / MLFLOW_TRACKING_URI / --tracking at an MLflow server"
        ) from None
    except ValueError:
        raise RexError(
            f"{uri} answers HTTP but not as an MLflow tracking server (its REST API did not "
            "answer JSON); point tracking.uri / MLFLOW_TRACKING_URI / --tracking at an MLflow server"
        ) from None
    except (urllib.error.URLError, OSError) as exc:
        reason = getattr(exc, "reason", exc)
        raise RexError(
            f"MLflow tracking server {uri} does not answer ({reason}); start it or set "
            "tracking.uri / MLFLOW_TRACKING_URI to a store that exists"
        ) from None


def last_macro_f1_pct(metrics: dict, stage: str) -> float:
    """A run's last ``stage`` macro-F1 in per cent from its metrics (``nan`` when it logged none).

    The same two names as :func:`macro_f1_history`: per cent, or an older store's share.
    """
    if f"{stage}_macro_f1_pct" in metrics:
        return metrics[f"{stage}_macro_f1_pct"]
    return 100 * metrics.get(f"{stage}_macro_f1", float("nan"))


def macro_f1_history(client, run_id: str, stage: str) -> list[tuple[int, float]]:
    """A training run's ``stage`` macro-F1 per epoch, as ``(epoch, share in [0, 1])`` points.

    Runs log it in per cent (``val_macro_f1_pct``); runs of stores written before that
    logged the share itself (``val_macro_f1``), which is read when the first is absent.
    A resumed run may log an epoch again: the last value of each epoch counts.
    """
    history = client.get_metric_history(run_id, f"{stage}_macro_f1_pct")
    scale = 100.0
    if not history:
        history, scale = client.get_metric_history(run_id, f"{stage}_macro_f1"), 1.0
    by_epoch = {}
    for metric in sorted(history, key=lambda m: (m.step, m.timestamp)):
        by_epoch[metric.step] = metric.value / scale
    return [(epoch + 1, by_epoch[step]) for epoch, step in enumerate(sorted(by_epoch))]
