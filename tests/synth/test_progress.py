"""Progress on the terminal: every phase of a synthesis reports (the heuristic start,
the search, each probe of an explanation), and the command shows it on stderr once the
run has taken a second and a half. Nothing here waits on the clock: the first report of
each phase always goes through, and the ticker's start is moved instead of sleeping."""

from __future__ import annotations

import pytest

from metah_py.commands.synthesize import _Ticker
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.model import System
from metah_py.synth.search import Progress
from metah_py.synth.synthesize import synthesize


def _load(text: str) -> System:
    diags = Diagnostics()
    system = load_text(text, "<m>", diags)
    assert system is not None and not diags.has_errors, diags.items
    return system


def _many(n: int) -> System:
    text = ["processor cpu is", "  scheduling => rate_monotonic;", "end cpu;"]
    for i in range(n):
        text += [f"process p{i} is", "attributes",
                 f"  period => one of ({10 + i} ms, {20 + 2 * i} ms, {40 + 3 * i} ms);",
                 f"  execution_time => {1 + (i % 3) * 0.5} ms;", f"end p{i};"]
    text += ["application app is", f"  processes {', '.join(f'p{i}' for i in range(n))};",
             "  on cpu;", "end app;"]
    return _load("\n".join(text) + "\n")


def test_the_heuristic_start_reports_progress() -> None:
    seen: list[Progress] = []
    r = synthesize(_many(12), timeout_s=None, work=200_000, progress=seen.append)
    assert r.status in ("feasible", "unknown") and r.stopped_by == "work"
    assert seen and seen[0].stage == "max-rate (heuristic start)"


def test_an_explanation_reports_progress_per_relaxation() -> None:
    text = "\n".join([
        "processor cpu is", "  scheduling => rate_monotonic;", "end cpu;",
        "process a is", "attributes", "  period => 5 ms;", "  execution_time => 3 ms;",
        "end a;", "process b is", "attributes", "  period => 7 ms .. 9 ms step 0.25 ms;",
        "  execution_time => 3.25 ms;", "end b;",
        "application app is", "  processes a, b;", "  on cpu;", "end app;"]) + "\n"
    seen: list[Progress] = []
    r = synthesize(_load(text), timeout_s=None, work=50_000_000, progress=seen.append)
    assert r.status == "infeasible"
    stages = [p.stage for p in seen]
    assert stages[0] == "max-rate"
    assert any(s.startswith("explaining: relaxation up:b") for s in stages), stages


def test_the_ticker_shows_progress_after_a_second_and_a_half(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("METAH_PROGRESS", "always")  # stderr is captured: not a terminal
    late = _Ticker(quiet=False)
    late.start -= 2.0  # as if the run had started two seconds ago
    late(Progress("max-rate", 3, 2, 0.0, None))
    assert "synthesize: max-rate: 3 proposals, 2 cuts learnt" in capsys.readouterr().err
    early = _Ticker(quiet=False)
    early.start += 3600.0  # well under a second and a half
    early(Progress("max-rate", 3, 2, 0.0, None))
    quiet = _Ticker(quiet=True)
    quiet.start -= 2.0
    quiet(Progress("max-rate", 3, 2, 0.0, None))
    monkeypatch.setenv("METAH_PROGRESS", "never")
    piped = _Ticker(quiet=False)
    piped.start -= 2.0
    piped(Progress("max-rate", 3, 2, 0.0, None))
    assert capsys.readouterr().err == ""
