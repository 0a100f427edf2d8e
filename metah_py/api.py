"""The public Python API: load a model, analyse it, simulate it (``docs/api.md``).

These three functions are what ``metah check``, ``metah analyze`` and ``metah simulate``
run, for scripts and notebooks; the results are the frozen report types the CLI renders.

>>> import metah_py
>>> from metah_py.resources import models_dir
>>> system = metah_py.load(models_dir() / "figure8.mh")
>>> [(p.name, p.period_ns) for p in system.processes]
[('A', 5000000), ('B', 7000000)]

The paper's Figure 8 pair misses under rate-monotonic priorities:

>>> report = metah_py.analyze(system)
>>> report.feasible
False
>>> cpu = report.applications[0].modes[0].processors[0]
>>> cpu.policy.label, [(p.name, p.response_time_ns) for p in cpu.processes]
('rate monotonic', [('A', 2000000), ('B', 7250000)])
>>> print(report.verdict.reasons[0].subject)
cpu

and the simulator, cross-checked against the analysis, sees the miss:

>>> (mode,) = metah_py.simulate(system)
>>> run = mode.runs[0]
>>> run.check.ok, run.result.misses > 0, run.result.stats[1].max_response_ns
(True, True, 7250000)

A model with errors raises :class:`~metah_py.diagnostics.DiagnosticError` carrying every
located diagnostic:

>>> try:
...     metah_py.load("no/such/model.mh")
... except metah_py.DiagnosticError as exc:
...     print(exc.diagnostics[0].code)
MH103
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike

from metah_py.analysis.report import SystemReport
from metah_py.analysis.simulation import ModeRuns, all_modes, simulate_system
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.diagnostics import DiagnosticError
from metah_py.model import System
from metah_py.validate.load import load_checked

__all__ = ["AnalysisConfig", "DiagnosticError", "analyze", "load", "simulate"]


def load(path: str | PathLike[str]) -> System:
    """Parse and validate the model in ``path``; its :class:`~metah_py.model.System`.

    Raises :class:`DiagnosticError` with every error (``exc.diagnostics``: located
    :class:`~metah_py.diagnostics.Diagnostic` objects with their codes) when the model is
    not valid; warnings do not raise."""
    loaded = load_checked(str(path))
    errors = [d for d in loaded.diagnostics if d.severity.value == "error"]
    if errors or loaded.system is None:
        raise DiagnosticError(errors)
    return loaded.system


def analyze(system: System, config: AnalysisConfig | None = None) -> SystemReport:
    """The exact analysis of every application, mode and processor of ``system`` (what
    ``metah analyze`` reports): :func:`metah_py.analysis.system.analyse_system`."""
    return analyse_system(system, config)


def simulate(system: System, modes: Sequence[str] | None = None,
             horizon_ns: int | None = None, *, record: bool = True) -> list[ModeRuns]:
    """Simulate every processor of every mode of ``system`` (only ``modes`` when given) for
    ``horizon_ns`` (default: the hyperperiod), each run cross-checked against the
    analysis (``ProcessorRun.check``): :func:`metah_py.analysis.simulation.simulate_system`.
    """
    return simulate_system(system, all_modes(system, modes), horizon_ns, record=record)
