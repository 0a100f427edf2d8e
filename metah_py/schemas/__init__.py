"""JSON Schema files of every ``--format json`` output (shipped in the wheel).

Each output names its schema in its ``schema`` key (``"metah-analyze/1"``); the file is
``<name with '/' as '-'>.schema.json`` here (``metah-analyze-1.schema.json``), a JSON
Schema (draft 2020-12) that tools can validate against. Tests validate real outputs
with ``jsonschema``. The schemas pin the keys and types other tools rely on; outputs may
carry more keys (additions are compatible; removals and renames are a new version).
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

NAMES = ("metah-analyze/1", "metah-simulate/1", "metah-synthesize/1", "metah-run/1",
         "mlab2mh-network/1", "metah-check/1", "metah-allocate/1", "metah-calibrate/1",
         "mlab2mh-coverage/1", "metah-run-zenoh/1")


def file_name(schema: str) -> str:
    """``"metah-analyze/1"`` -> ``"metah-analyze-1.schema.json"``."""
    return schema.replace("/", "-") + ".schema.json"


def load(schema: str) -> dict[str, Any]:
    """The JSON Schema of the output whose ``schema`` key is ``schema``."""
    text = resources.files(__name__).joinpath(file_name(schema)).read_text(encoding="utf-8")
    data: dict[str, Any] = json.loads(text)
    return data
