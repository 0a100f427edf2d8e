"""Shared helpers of the generator tests: running the CLI in-process, Graphviz and
Chromium availability (skip locally, fail under CI=true)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

from metah_py.cli import main

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
GOLDEN = Path(__file__).with_name("golden")


def need(program: str) -> str:
    """Path of ``program``; skip the test when it is missing, unless CI=true."""
    found = shutil.which(program)
    if found is None:
        msg = f"'{program}' is not installed (run ./bootstrap.sh)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return found


def metah(*argv: str | Path) -> int:
    return main([str(a) for a in argv])


def dot_objects(text: str) -> dict[str, Any]:
    """Graphviz's own reading of DOT ``text`` (``dot -Tjson0``); fails if dot rejects it."""
    exe = need("dot")
    proc = subprocess.run([exe, "-Tjson0"], input=text.encode("utf-8"), capture_output=True,
                          check=False, timeout=60)
    assert proc.returncode == 0, proc.stderr.decode()
    assert not proc.stderr.strip(), proc.stderr.decode()
    data: dict[str, Any] = json.loads(proc.stdout)
    return data


def check_golden(name: str, text: str, update: bool) -> None:
    path = GOLDEN / name
    if update or not path.exists():
        GOLDEN.mkdir(exist_ok=True)
        path.write_text(text, encoding="utf-8")
        if not update:
            pytest.fail(f"golden file {name} was missing and has been written; re-run")
        return
    assert text == path.read_text(encoding="utf-8"), (
        f"{name} differs from its golden file; run pytest --update-golden if intended")
