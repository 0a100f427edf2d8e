"""``metah allocate``: the optimal search equals an exhaustive enumeration of every
assignment, each judged by the full system analysis (independent of the search's own
per-processor checks); the heuristics' answers are verified and never beat the optimum;
the command writes a model that ``metah analyze`` accepts."""

from __future__ import annotations

import itertools
import json
import os
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis.allocate import allocate, bind
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.analysis.verdict import combine, mode_verdict
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.model import (
    Apart,
    Application,
    Binding,
    ExecTime,
    Process,
    Processor,
    Scheduling,
    System,
)
from metah_py.validate import validate

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "40"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def systems(draw: st.DrawFn) -> System:
    n_cpu = draw(st.integers(1, 3))
    cpus = tuple(Processor(f"c{i}", draw(st.sampled_from(
        [Scheduling.RATE_MONOTONIC, Scheduling.EDF, Scheduling.DEADLINE_MONOTONIC])),
        draw(st.sampled_from([0, 0, 1]))) for i in range(n_cpu))
    n = draw(st.integers(1, 5))
    procs = []
    for i in range(n):
        t = draw(st.sampled_from([4, 6, 8, 12, 24]))
        c = draw(st.integers(1, t))
        d = draw(st.integers(max(1, c), t))
        procs.append(Process(f"p{i}", period_ns=t, deadline_ns=d, execution_time=ExecTime(c)))
    pinned = draw(st.lists(st.integers(0, n - 1), max_size=2, unique=True))
    bindings = tuple(Binding(cpus[draw(st.integers(0, n_cpu - 1))].name, (f"p{i}",))
                     for i in pinned)
    apart = ()
    if n >= 2 and draw(st.booleans()):  # replicas: pairwise different processors
        group = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=3, unique=True))
        apart = (Apart(tuple(f"p{i}" for i in group)),)
    app = Application("app", tuple(p.name for p in procs), bindings=bindings, apart=apart)
    return System(processors=cpus, processes=tuple(procs), applications=(app,))


def _apart_ok(system: System, placement: dict[str, str]) -> bool:
    app = system.applications[0]
    for ap in app.apart:
        where = [placement.get(p) or app.processor_of(p) for p in ap.processes]
        if len(set(where)) < len(where):
            return False
    return True


def _ok(system: System) -> bool:
    rep = analyse_system(system, AnalysisConfig(sensitivity=False, advice=False,
                                                breakdown=False))
    return combine([mode_verdict(a.name, m) for a in rep.applications for m in a.modes]).ok


def _key(system: System, placement: dict[str, str], objective: str
         ) -> tuple[Fraction | int, Fraction | int]:
    app = system.applications[0]
    procs = system.process_map()
    load: dict[str, Fraction] = {}
    for p in app.processes:
        cpu = placement.get(p) or app.processor_of(p)
        assert cpu is not None
        t = procs[p].execution_time
        assert t is not None and procs[p].period_ns
        load[cpu] = load.get(cpu, Fraction(0)) + Fraction(t.worst, procs[p].period_ns)
    used, peak = len(load), max(load.values())
    return (used, peak) if objective == "processors" else (peak, used)


def _brute(system: System, objective: str
           ) -> tuple[tuple[Fraction | int, Fraction | int] | None, int]:
    app = system.applications[0]
    free = [p for p in app.processes if app.processor_of(p) is None]
    cpus = [c.name for c in system.processors]
    best = None
    count = 0
    for combo in itertools.product(cpus, repeat=len(free)):
        placement = dict(zip(free, combo, strict=True))
        if _apart_ok(system, placement) and _ok(bind(system, app, placement)):
            count += 1
            k = _key(system, placement, objective)
            best = k if best is None or k < best else best
    return best, count


@SETTINGS
@given(systems(), st.sampled_from(["processors", "balance"]))
def test_optimal_equals_brute_force_and_heuristic_is_sound(system: System,
                                                           objective: str) -> None:
    best, _ = _brute(system, objective)
    opt = allocate(system, optimal=True, objective=objective)
    heur = allocate(system, objective=objective)
    if best is None:
        assert opt.status == "infeasible"
        assert heur.status in ("not_found", "infeasible")
        return
    assert opt.status == "allocated" and opt.system is not None
    assert _ok(opt.system) and _apart_ok(system, dict(opt.placement))
    assert _key(system, dict(opt.placement), objective) == best
    if heur.status == "allocated":
        assert heur.system is not None and _ok(heur.system)
        assert _apart_ok(system, dict(heur.placement))
        assert _key(system, dict(heur.placement), objective) >= best
    else:
        assert heur.status == "not_found"


MODEL = """\
processor c1 is
end c1;
processor c2 is
end c2;
processor c3 is
end c3;
process a is
attributes
  period => 10 ms;
  execution_time => 6 ms;
end a;
process b is
attributes
  period => 10 ms;
  execution_time => 5 ms;
end b;
process c is
attributes
  period => 20 ms;
  execution_time => 8 ms;
end c;
process d is
attributes
  period => 5 ms;
  execution_time => 2 ms;
end d;
process e is
attributes
  period => 40 ms;
  execution_time => 4 ms;
end e;
application app is
  processes a, b, c, d, e;
  on c3 (e);
end app;
"""


def test_allocate_command_writes_an_analysable_model(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    src, out = tmp_path / "m.mh", tmp_path / "out.mh"
    src.write_text(MODEL)
    assert main(["allocate", str(src), "--optimal", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    # first-fit decreasing needs three processors; two suffice (b, d join e on c3)
    assert "2 processors used" in text
    assert "on c3 (b, d);" in out.read_text()
    assert main(["analyze", str(out)]) == 0
    capsys.readouterr()
    assert main(["allocate", str(src), "-o", str(out), "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == "metah-allocate/1" and doc["processors_used"] == 3


def test_apart_replicas_go_to_different_processors(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]
                                                   ) -> None:
    """Without ``apart`` b and d join e on c3; as replicas of a they may not share its
    processor, and three replicas need three processors."""
    src, out = tmp_path / "m.mh", tmp_path / "out.mh"
    src.write_text(MODEL.replace("  on c3 (e);", "  on c3 (e);\n  apart (b, d, e);"))
    assert main(["allocate", str(src), "--optimal", "-o", str(out)]) == 0
    capsys.readouterr()
    text = out.read_text()
    assert "apart (b, d, e);" in text
    diags = Diagnostics()
    system = load_file(out, diags)
    assert system is not None and not [d for d in validate(system)
                                       if d.severity.value == "error"]
    (app,) = system.applications
    assert len({app.processor_of(p) for p in ("b", "d", "e")}) == 3
    src.write_text(MODEL.replace("  on c3 (e);", "  on c3 (e, d);\n  apart (e, d);"))
    assert main(["check", str(src)]) == 1
    assert "[MH441]" in capsys.readouterr().out


def test_allocate_impossible_and_errors(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "m.mh"
    src.write_text(MODEL.replace("6 ms", "11 ms"))  # a alone overloads any processor
    assert main(["allocate", str(src), "--optimal"]) == 3
    assert "No allocation" in capsys.readouterr().out
    assert main(["allocate", str(src)]) == 6
    capsys.readouterr()
    src.write_text(MODEL.replace("on c3 (e);", "on c9 (e);"))
    assert main(["allocate", str(src)]) == 1
    assert "[MH201]" in capsys.readouterr().err
