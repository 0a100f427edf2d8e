"""Modes that share a processor's task set, or a connection whose two ends keep their
timing, share one analysis inside :func:`analyse_system` (issue 15: a translated
robot's FSA states often differ in a few nodes). Sharing must never change a result:
every mode analysed with all the others equals that mode analysed alone."""

from __future__ import annotations

from pathlib import Path

import pytest

import metah_py.analysis.system as system_module
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.synth.determine import free_items
from tests.conftest import ROOT

MODELS = ROOT / "models"

SHARED = """processor cpu is
  scheduling => rate_monotonic;
end cpu;
processor io is
  scheduling => edf;
end io;
process a is
  x : out data Float;
attributes
  period => 10 ms;
  nodes => (n1 => 1 ms, n2 => 2 ms);
end a;
process b is
  x : in data Float;
  y : out data Float;
attributes
  period => 20 ms;
  execution_time => 5 ms;
end b;
process c is
  y : in data Float;
attributes
  period => 40 ms;
  execution_time => 3 ms;
end c;
application app is
  processes a, b, c;
  connections
    a.x -> b.x;
    b.y -> c.y { timing => immediate; };
  on cpu;
  on io (c);
  modes
    initial mode m0 is nodes a.n1, a.n2; end m0;
    mode m1 is nodes a.n1; end m1;
    mode m2 is nodes a.n1, a.n2; end m2;
    mode m3 is processes a, b; nodes a.n2; end m3;
    mode m4 is processes a, b; nodes a.n1, a.n2; end m4;
  end app;
"""


def _determined() -> list[str]:
    """The example models without free choices (those are analysed at a worst case)."""
    out = []
    for p in sorted(MODELS.glob("*.mh")):
        system = load_file(p, Diagnostics())
        if system is not None and not any(free_items(system, a) for a in system.applications):
            out.append(p.name)
    return out


@pytest.mark.parametrize("model", ["shared", *_determined()])
def test_a_mode_analysed_with_the_others_equals_it_alone(model: str, tmp_path: Path) -> None:
    path = MODELS / model
    if model == "shared":  # modes with equal task sets on both processors
        path = tmp_path / "shared.mh"
        path.write_text(SHARED, encoding="utf-8")
    diags = Diagnostics()
    system = load_file(path, diags)
    assert system is not None, list(diags)
    assert not any(free_items(system, app) for app in system.applications)
    together = analyse_system(system, AnalysisConfig())
    for app in together.applications:
        for mode in app.modes:
            alone = analyse_system(system, AnalysisConfig(modes=(mode.name,)))
            got = next(a for a in alone.applications if a.name == app.name)
            assert got.modes == (mode,), (model, app.name, mode.name)


def test_equal_task_sets_are_analysed_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                           ) -> None:
    path = tmp_path / "shared.mh"
    path.write_text(SHARED, encoding="utf-8")
    system = load_file(path, Diagnostics())
    assert system is not None
    calls: list[str] = []
    real = system_module._processor

    def spy(system: object, cpu_name: str, *args: object, **kw: object) -> object:
        calls.append(cpu_name)
        return real(system, cpu_name, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(system_module, "_processor", spy)
    analyse_system(system, AnalysisConfig())
    # m0 = m2 = m4 on cpu (c runs on io), m0 = m1 = m2 on io: 3 + 1 analyses, not 8
    assert sorted(calls) == ["cpu", "cpu", "cpu", "io"]

