"""Helpers for the runtime tests: models from text, runs, independent LET oracles."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.runtime import RunOptions, RunResult, run
from metah_py.runtime.build import build_application
from metah_py.runtime.records import JobRecord
from metah_py.runtime.spec import ApplicationSpec
from metah_py.validate import validate


def spec_of(text: str, app: str | None = None) -> ApplicationSpec:
    diags = Diagnostics()
    system = load_text(text, "<test>", diags)
    assert system is not None and not diags.has_errors, diags.items
    errors = [d for d in validate(system) if d.severity.value == "error"]
    assert not errors, errors
    return build_application(system, app)


def virtual(app: ApplicationSpec, duration_ns: int, **kw: object) -> RunResult:
    """A deterministic run: one interpreter, virtual clock, synthetic worst-case load."""
    opts = RunOptions(duration_ns=duration_ns, isolation="none", clock="virtual",
                      synthetic=kw.pop("synthetic", "worst"), **kw)  # type: ignore[arg-type]
    return run(app, options=opts)


def let_expected(a: int, t_p: int, o_p: int, d_p: int) -> int | None:
    """Independent LET oracle: the latest producer job released at o_p + j t_p whose
    visibility instant (release + deadline) is <= a."""
    j = None
    k = 0
    while o_p + k * t_p + d_p <= a:
        j = k
        k += 1
    return j


def realtime_permitted() -> bool:
    try:
        before = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, before[0], before[1])
        return True
    except (OSError, AttributeError):
        return False


def need_realtime() -> None:
    if not realtime_permitted():
        pytest.skip("SCHED_FIFO not permitted here (timing assertions need it); the "
                    "semantic tests still run")


ROOT = Path(__file__).resolve().parents[2]


def node_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str,
                source: str) -> object:
    """Write ``source`` as module ``name`` in ``tmp_path``, import it fresh."""
    import importlib
    import sys

    (tmp_path / f"{name}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop(name, None)
    return importlib.import_module(name)


def stolen_ns(records: Sequence[JobRecord], job: JobRecord) -> int:
    """Wall time between the runtime seeing ``job``'s release and its completion in which
    no job of the run was executing or doing its runtime work (the job is pending all that
    time, so a work-conserving processor is never idle there): the span minus the CPU
    time of the jobs that ran in it. A job that started before the span counts with all
    of its CPU time up to its wall overlap with the span (the strict reading)."""
    lo, hi = job.seen_ns, job.end_ns
    cpu = 0
    for r in records:
        if r.end_ns < 0 or r.start_ns < 0 or r.end_ns <= lo or r.start_ns >= hi:
            continue
        own = r.exec_ns + r.overhead_ns
        cpu += own if r.start_ns >= lo and r.end_ns <= hi else min(
            own, min(r.end_ns, hi) - max(r.start_ns, lo))
    return max(0, hi - lo - cpu)
