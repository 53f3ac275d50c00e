"""What a model folder ships, read without torch (the experiment's status asks it of every row)."""

from __future__ import annotations

import json
from pathlib import Path

MODEL_JSON = "model.json"  # a shipped folder's record: its dataset, recipe, figures and run id


def shipped_run_id(out) -> str | None:
    """The run id of the model shipped in folder ``out``, None when none is."""
    try:
        return json.loads((Path(out) / MODEL_JSON).read_text()).get("run_id")
    except (OSError, ValueError):
        return None
