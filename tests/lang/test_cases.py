"""Every ``tests/cases/*.mh`` file reports exactly the diagnostics its comments expect."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from metah_py.commands.common import load_checked
from tests.conftest import CASES, expectations

CASE_FILES = sorted(CASES.glob("*.mh"))


@pytest.mark.parametrize("path", CASE_FILES, ids=lambda p: p.name)
def test_case(path: Path) -> None:
    expected = expectations(path)
    assert expected, f"{path.name} declares no expectations"
    got = Counter(
        (d.span.line, d.severity.value, d.code)
        for d in load_checked(str(path)).diagnostics
        if d.severity.value in ("error", "warning")
    )
    assert got == expected, _diff(got, expected)


def _diff(got: Counter[tuple[int, str, str]], expected: Counter[tuple[int, str, str]]) -> str:
    missing = expected - got
    extra = got - expected
    return f"missing: {sorted(missing)}\nunexpected: {sorted(extra)}"
