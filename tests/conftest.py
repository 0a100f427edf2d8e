"""Shared test configuration.

``tests/cases/*.mh`` are data-driven error cases (mypy's test-data style): a line that
must carry a diagnostic ends with ``-- E: CODE [CODE...]`` (errors) or ``-- W: CODE``
(warnings). Each file becomes one test that checks the exact multiset of
(line, severity, code) that ``metah check`` reports.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "tests" / "cases"
_EXPECT = re.compile(r"([EW]):\s*((?:MH\d{3}\s*)+)")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="rewrite golden files instead of comparing against them")


# Tests whose outcome depends on this machine's timing: they run one at a time, on one
# xdist worker (see pyproject.toml's addopts), and with the machine to themselves: while
# one runs, the other workers wait between their tests (a busy neighbour made a VM steal
# tens of milliseconds from pinned SCHED_FIFO threads, and timing claims failed).
_TIMING = ("tests/runtime/", "tests/robot/test_explore.py", "tests/robot/test_calibrate.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.nodeid.startswith(_TIMING):
            item.add_marker(pytest.mark.xdist_group("timing"))


@pytest.fixture(autouse=True)
def _machine_share(request: pytest.FixtureRequest,
                   tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Under xdist, a timing test holds the machine exclusively; any other test holds it
    shared. A gate lock keeps a waiting timing test from being starved: it takes the gate
    first, so no new shared holder enters while it waits for the current one to end."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        yield
        return
    import fcntl

    root = tmp_path_factory.getbasetemp().parent  # shared by the session's workers
    exclusive = request.node.nodeid.startswith(_TIMING)
    with open(root / "machine.gate", "a+b") as gate, open(root / "machine.lock", "a+b") as lock:
        if exclusive:
            fcntl.flock(gate, fcntl.LOCK_EX)
            fcntl.flock(lock, fcntl.LOCK_EX)
        else:
            fcntl.flock(gate, fcntl.LOCK_SH)
            fcntl.flock(lock, fcntl.LOCK_SH)
            fcntl.flock(gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
            if exclusive:
                fcntl.flock(gate, fcntl.LOCK_UN)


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
