"""The language is registered with textX: ``textx check model.mh`` works."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT

TEXTX = Path(sys.executable).parent / "textx"


def test_textx_lists_and_checks_language() -> None:
    listed = subprocess.run([str(TEXTX), "list-languages"], capture_output=True, text=True)
    assert listed.returncode == 0 and "metah" in listed.stdout + listed.stderr
    ok = subprocess.run([str(TEXTX), "check", str(ROOT / "models" / "goto_xy.mh")],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and "OK" in ok.stdout + ok.stderr
    bad = subprocess.run([str(TEXTX), "check", str(ROOT / "tests" / "cases" / "syntax_error.mh")],
                         capture_output=True, text=True)
    assert bad.returncode != 0 and "syntax_error.mh:4:1" in bad.stdout + bad.stderr
