"""The house rules' static checks run inside the suite, so the README's test command (and
with it ``.ci/run``) keeps ``ruff`` and ``mypy --strict`` clean by construction:
``ruff check metah_py tests bench generators`` and ``mypy --strict metah_py``. Both are
development dependencies (``pyproject.toml``, installed by ``bootstrap.sh``); their
absence is a failure, not a skip."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT

BIN = Path(sys.executable).parent


def _run(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, check=False)


def test_ruff_is_clean() -> None:
    done = _run(str(BIN / "ruff"), "check", "--no-cache", "metah_py", "tests", "bench",
                "generators")
    assert done.returncode == 0, done.stdout + done.stderr


def test_mypy_strict_is_clean() -> None:
    done = _run(sys.executable, "-m", "mypy", "--strict", "metah_py")
    assert done.returncode == 0, done.stdout + done.stderr
