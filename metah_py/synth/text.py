"""Text and JSON of a synthesis result (strings and dicts only; the command prints)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Any

from metah_py.analysis.verdict import verdict_json
from metah_py.lang.times import format_time
from metah_py.synth.explain import EXPLAIN_WORK, Explanation
from metah_py.synth.render import format_value, render_requirements
from metah_py.synth.report import frac, requirement_dims, requirements_json
from metah_py.synth.search import Progress
from metah_py.synth.synthesize import ObjectiveValue, Result

__all__ = ["WhyNot", "result_json", "result_text", "why_not"]

SCHEMA = "metah-synthesize/1"


@dataclass(frozen=True, slots=True)
class WhyNot:
    """A better option of a choice that the result does not take, and why."""

    choice: str
    option: str
    quality: Fraction
    chosen: str
    explanation: Explanation | None
    """Why the model is infeasible with this option; ``None`` when it is feasible alone
    (then the other choices' options are what it conflicts with)."""
    status: str


def why_not(result: Result, timeout_s: float | None, work: int | None = None,
            progress: Callable[[Progress], None] | None = None) -> list[WhyNot]:
    """For ``max-quality``: each option of higher quality than the chosen one, and the
    reason it could not be taken (a synthesis of the model with that option forced,
    with half the limits of the first; its progress reported under "why not")."""
    from metah_py.synth.synthesize import synthesize

    if result.assignment is None or not any(o.objective.kind == "max-quality"
                                            for o in result.objectives):
        return []
    prob = result.problem
    out = []
    for c in prob.app.choices:
        chosen = result.assignment.options.get(c.name)
        q = next(o.quality for o in c.options if o.name == chosen)
        for better in sorted((o for o in c.options if o.quality > q),
                             key=lambda o: -o.quality):
            forced_app = replace(prob.app, choices=tuple(
                replace(x, options=(better,)) if x.name == c.name else x
                for x in prob.app.choices))
            forced = replace(prob.system, applications=tuple(
                forced_app if a.name == prob.app.name else a
                for a in prob.system.applications))
            relay = None
            if progress is not None:
                def relay(p: Progress, label: str = f"why not {better.name}",
                          report: Callable[[Progress], None] = progress) -> None:
                    report(Progress(f"{label}: {p.stage}", p.iterations, p.cuts,
                                    p.elapsed_s, p.best))
            r = synthesize(forced, prob.app.name, objectives="max-rate",
                           timeout_s=None if timeout_s is None else max(2.0, timeout_s / 2),
                           work=None if work is None else max(1, work // 2),
                           progress=relay)
            out.append(WhyNot(c.name, better.name, better.quality, chosen or "",
                              r.explanation, r.status))
    return out


# --- text ---------------------------------------------------------------------------------


def _objective_line(ov: ObjectiveValue, result: Result) -> str:
    kind = ov.objective.kind
    state = "optimal" if ov.optimal else "best found"
    if ov.exact is None:
        return f"  {ov.objective.text}: not reached"
    if kind == "max-rate":
        val = format_time(int(ov.value)) if ov.value is not None and ov.value.denominator == 1 \
            else f"{ov.value} ns"
        return f"  {ov.objective.text}: sum of weighted free periods = {val} ({state})"
    if kind == "min-utilization":
        return (f"  {ov.objective.text}: busiest processor at {float(ov.value or 0):.2%} "
                f"({ov.value}) ({state})")
    if kind == "max-slack":
        return (f"  {ov.objective.text}: smallest relative slack {float(ov.value or 0):.2%} "
                f"({ov.value}) ({state})")
    if kind == "max-quality":
        return f"  {ov.objective.text}: total quality {ov.value} ({state})"
    assert ov.objective.param is not None
    dim = result.problem.dims.get(ov.objective.param, (0, 0))
    if ov.value is not None:
        return f"  {ov.objective.text}: {format_value(ov.value, dim)} ({state}, exact)"
    achieved = format_value(ov.achieved, dim) if ov.achieved is not None else "?"
    where = "below" if ov.objective.kind == "max" else "above"
    return (f"  {ov.objective.text}: {ov.decimal} ({state}), irrational: the "
            f"{ov.algebraic_text} (SI units); the model uses {achieved}, just {where} it, "
            f"verified")


def result_text(result: Result, reasons: list[WhyNot], written: str | None) -> str:
    objs = ", then ".join(o.objective.text for o in result.objectives)
    lines = [f"Synthesis of application {result.application} ({objs}): {result.status}"]
    a = result.assignment
    prob = result.problem
    if a is not None and result.system is not None:
        procs = result.system.process_map()
        for c in prob.app.choices:
            o = a.options.get(c.name)
            q = next(x.quality for x in c.options if x.name == o)
            lines.append(f"  choice {c.name} = {o} (quality {q})")
        for p in prob.members:
            if p in a.periods:
                lines.append(f"  {p}.period = {format_time(a.periods[p])}")
        for cpu in sorted(prob.free_priority_cpus):
            on = sorted((p for p in a.priorities if prob.cpu_of[p] == cpu),
                        key=lambda p: -a.priorities[p])
            lines.append(f"  priorities on {cpu} (highest first): {', '.join(on)}")
        for par in prob.parameters:
            v = a.parameters[par.name]
            lines.append(f"  {par.name} = {format_value(v, prob.dims.get(par.name, (0, 0)))}"
                         f" ({v})")
        del procs
        lines.append("Objectives:")
        lines += [_objective_line(ov, result) for ov in result.objectives]
        lines += ["Verdict of the exact analysis of the result: every requirement holds"]
        if result.report is not None:
            for app in result.report.applications:
                if app.name != result.application:
                    continue
                for m in app.modes:
                    where = "" if len(app.modes) == 1 and m.name == "default" else \
                        f" (mode {m.name})"
                    for pr in m.processors:
                        lines.append(f"  {pr.name}{where}: utilization "
                                     f"{float(pr.utilization.utilization):.1%}, feasible")
        req = render_requirements([r for r in result.requirements
                                   if r.application == result.application],
                                  requirement_dims(result.system))
        lines += ["  " + x for x in req.splitlines()]
        for n in result.notes:
            lines.append(f"Note: {n}")
    elif result.status == "infeasible" and result.explanation is not None:
        lines += _explanation(result.explanation)
    elif result.status == "unknown":
        lines.append(f"  the search gave up after {result.elapsed_s:.1f} s without a verified "
                     f"assignment ({_raise(result)})")
    if result.status == "feasible":
        lines.append(f"Not proved optimal: the {_limit(result)} ran out first ({_raise(result)} "
                     f"to let the proof finish)")
    for w in reasons:
        lines.append(f"Why not option {w.option} of choice {w.choice} (quality {w.quality}):")
        if w.explanation is not None:
            lines += ["  " + x for x in _explanation(w.explanation)]
        elif w.status in ("optimal", "feasible"):
            lines.append("  it is feasible on its own, but not together with the better "
                         "options of the other choices")
        else:
            lines.append(f"  undecided ({w.status})")
    start = ", started from the heuristic's verified assignment" \
        if result.search.heuristic else ""
    lines.append(f"Search: {_n(result.iterations, 'proposal')}, {_n(result.cuts, 'cut')} "
                 f"learnt from the exact analysis{start}, work {result.work}, "
                 f"{result.elapsed_s:.2f} s")
    if written:
        lines.append(f"Wrote {written}")
    return "\n".join(lines) + "\n"


def _explanation(e: Explanation) -> list[str]:
    lines = ["No assignment meets every requirement; the conflict (each item is needed):"]
    lines += [f"  {c.span}: {c.text}" for c in e.conflicts]
    if e.relaxations:
        best, *others = e.relaxations
        lines.append("Smallest single relaxation that restores feasibility (verified):")
        lines.append(f"  {best.change}   [{best.span}]")
        if others:
            lines.append("Other single relaxations (verified):")
            lines += [f"  {r.change}   [{r.span}]" for r in others]
    else:
        lines.append("No single relaxation of a bound in the conflict restores feasibility"
                     + (" (as far as decided)." if e.undecided else "."))
    if e.undecided:
        lines.append(f"Not decided within the explanation's budget ({EXPLAIN_WORK // 10**6} "
                     f"million units of work): "
                     + ", ".join(_relaxation_name(k) for k in e.undecided))
    return lines


def _relaxation_name(key: str) -> str:
    """``up:motion`` -> ``longer motion.period``."""
    how, _, target = key.partition(":")
    return {"up": f"longer {target}.period", "down": f"shorter {target}.period",
            "latency": f"flow {target}'s latency", "constant": f"constant {target}",
            "parameter-high": f"{target}'s upper bound",
            "parameter-low": f"{target}'s lower bound",
            "constraint": f"constraint {target}"}.get(how, key)


# --- JSON ---------------------------------------------------------------------------------


def _explanation_json(e: Explanation | None) -> dict[str, Any] | None:
    if e is None:
        return None
    return {
        "conflicts": [{"kind": c.kind, "text": c.text, "path": c.span.path,
                       "line": c.span.line, "col": c.span.col} for c in e.conflicts],
        "relaxations": [{"target": r.target, "change": r.change,
                         "relative_change": frac(r.relative), "line": r.span.line}
                        for r in e.relaxations],
        "minimal_relaxation": e.relaxations[0].change if e.relaxations else None,
        "not_repairing": list(e.untried),
        "undecided": list(e.undecided),
    }


def result_json(result: Result, model: str, reasons: list[WhyNot],
                written: str | None) -> dict[str, Any]:
    a = result.assignment
    prob = result.problem
    doc: dict[str, Any] = {
        "schema": SCHEMA,
        "model": model,
        "application": result.application,
        "status": result.status,
        "objective": {
            "order": [o.objective.text for o in result.objectives],
            "terms": [{"kind": o.objective.text, "value": frac(o.value), "exact": o.exact,
                       "decimal": o.decimal, "optimal": o.optimal,
                       "achieved": frac(o.achieved),
                       "algebraic": None if o.polynomial is None else
                       {"polynomial": [str(c) for c in o.polynomial],
                        "root_index": o.root_index}} for o in result.objectives],
        },
        "assignment": None,
        "verification": None,
        "explanation": _explanation_json(result.explanation),
        "why_not": [{"choice": w.choice, "option": w.option, "quality": frac(w.quality),
                     "chosen": w.chosen, "status": w.status,
                     "explanation": _explanation_json(w.explanation)} for w in reasons],
        "notes": result.notes,
        "search": {"proposals": result.iterations, "cuts": result.cuts,
                   "elapsed_s": round(result.elapsed_s, 3),
                   "heuristic_start": result.search.heuristic, "work": result.work,
                   "stopped_by": result.stopped_by},
        "output": written,
    }
    if a is not None:
        doc["assignment"] = {
            "periods_ns": {p: a.periods[p] for p in prob.members if p in a.periods},
            "priorities": dict(sorted(a.priorities.items())),
            "parameters": {k: frac(v) for k, v in a.parameters.items()},
            "alternatives": dict(a.options),
        }
    if result.report is not None:
        doc["verification"] = {
            "feasible": result.report.verdict.ok,
            "verdict": verdict_json(result.report.verdict),
            "requirements": requirements_json(result.requirements),
        }
    return doc


def _limit(result: Result) -> str:
    return "work budget (--work)" if result.stopped_by == "work" else "time (--timeout)"


def _raise(result: Result) -> str:
    return "raise --work" if result.stopped_by == "work" else "raise --timeout"


def _n(k: int, word: str) -> str:
    return f"{k} {word}" if k == 1 else f"{k} {word}s"
