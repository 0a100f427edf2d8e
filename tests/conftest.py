"""Shared test configuration.

``tests/cases/*.mh`` are data-driven error cases (mypy's test-data style): a line that
must carry a diagnostic ends with ``-- E: CODE [CODE...]`` (errors) or ``-- W: CODE``
(warnings). Each file becomes one test that checks the exact multiset of
(line, severity, code) that ``metah check`` reports.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "tests" / "cases"
_EXPECT = re.compile(r"([EW]):\s*((?:MH\d{3}\s*)+)")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="rewrite golden files instead of comparing against them")


# Tests whose outcome depends on this machine's timing: they run one at a time, on one
# xdist worker (see pyproject.toml's addopts), never beside each other.
_TIMING = ("tests/runtime/", "tests/robot/test_explore.py", "tests/robot/test_calibrate.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.nodeid.startswith(_TIMING):
            item.add_marker(pytest.mark.xdist_group("timing"))


@pytest.fixture
def update_golden(request: pytest.FixtureRequest) -> bool:
    return bool(request.config.getoption("--update-golden"))


def expectations(path: Path) -> Counter[tuple[int, str, str]]:
    out: Counter[tuple[int, str, str]] = Counter()
    for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if "--" not in line:
            continue
        for m in _EXPECT.finditer(line.split("--", 1)[1]):
            sev = "error" if m.group(1) == "E" else "warning"
            for code in m.group(2).split():
                out[(lineno, sev, code)] += 1
    return out
