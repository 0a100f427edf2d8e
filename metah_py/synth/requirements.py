"""Requirements of a determined model beyond schedulability: named constraints and
``harmonic`` clauses, judged exactly with the analysis' response times.

A constraint that uses ``P.response`` is judged in every mode in which each such process
is active, with that mode's response time (an unbounded response makes it fail); a
constraint without response times is judged once. Values are exact rationals in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from metah_py.analysis.report import SystemReport
from metah_py.diagnostics import Span
from metah_py.model import Application, System
from metah_py.model.synth import Constraint
from metah_py.synth.expr import NS_PER_S, attrs_used, compare, evaluate
from metah_py.validate.synth import constant_values

__all__ = ["ConstraintCheck", "HarmonicCheck", "Requirements", "check_requirements",
           "harmonic_violations"]


@dataclass(frozen=True, slots=True)
class ConstraintCheck:
    """One constraint in one mode (``mode`` is ``None`` when no response is involved)."""

    name: str
    mode: str | None
    left: Fraction | None
    right: Fraction | None
    """Both sides in SI units; ``None`` when undefined (unbounded response, 1/0)."""
    holds: bool
    span: Span


@dataclass(frozen=True, slots=True)
class HarmonicCheck:
    processes: tuple[str, ...]
    violations: tuple[tuple[str, str], ...]
    """Pairs of processes whose periods do not divide one another."""
    span: Span

    @property
    def holds(self) -> bool:
        return not self.violations


@dataclass(frozen=True, slots=True)
class Requirements:
    application: str
    constraints: tuple[ConstraintCheck, ...]
    harmonic: tuple[HarmonicCheck, ...]

    @property
    def holds(self) -> bool:
        return all(c.holds for c in self.constraints) and all(h.holds for h in self.harmonic)


def harmonic_violations(periods: dict[str, int], names: tuple[str, ...]
                        ) -> tuple[tuple[str, str], ...]:
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            pa, pb = periods[a], periods[b]
            if max(pa, pb) % min(pa, pb):
                out.append((a, b))
    return tuple(out)


def check_constraint(c: Constraint, app: Application, system: System,
                     values: dict[str, Fraction],
                     responses: dict[str, int | None] | None, mode: str | None
                     ) -> ConstraintCheck:
    procs = system.process_map()

    def attr(process: str, name: str) -> Fraction | None:
        p = procs[process]
        if name == "period":
            assert p.period_ns is not None
            return Fraction(p.period_ns, NS_PER_S)
        if name == "deadline":
            d = p.effective_deadline_ns
            assert d is not None
            return Fraction(d, NS_PER_S)
        assert responses is not None
        r = responses.get(process)
        return None if r is None else Fraction(r, NS_PER_S)

    left = evaluate(c.left, values, attr)
    right = evaluate(c.right, values, attr)
    return ConstraintCheck(c.name, mode, left, right, compare(c.op, left, right), c.span)


def check_requirements(system: System, report: SystemReport) -> list[Requirements]:
    """Judge every constraint and harmonic clause of every application of a determined,
    analysed model."""
    out = []
    for app, app_rep in zip(system.applications, report.applications, strict=True):
        values = constant_values(app)
        checks: list[ConstraintCheck] = []
        per_mode: list[tuple[str, dict[str, int | None]]] = []
        for m in app_rep.modes:
            responses = {p.name: p.response_time_ns for cpu in m.processors
                         for p in cpu.processes}
            per_mode.append((m.name, responses))
        for c in app.constraints:
            uses = {p for p, a in attrs_used(c.left) | attrs_used(c.right) if a == "response"}
            if not uses:
                checks.append(check_constraint(c, app, system, values, None, None))
                continue
            for mode, responses in per_mode:
                if uses <= set(responses):
                    checks.append(check_constraint(c, app, system, values, responses, mode))
        procs = system.process_map()
        periods = {n: procs[n].period_ns or 0 for n in app.processes}
        harm = tuple(
            HarmonicCheck(names, harmonic_violations(periods, names), h.span)
            for h in app.harmonic
            for names in [h.processes if h.processes is not None else app.processes]
        )
        out.append(Requirements(app.name, tuple(checks), harm))
    return out
