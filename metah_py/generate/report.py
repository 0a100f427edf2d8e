"""The HTML report: one self-contained file (inline CSS and SVG, no scripts, nothing
fetched) with, per application and mode, the verdict in the paper's words, the
per-process table with the simulated responses next to the analysed ones, the
explanation and advice, buffers and flows, the architecture diagram and the Gantt chart.

:func:`render_report` is pure apart from calling the SVG renderer it is given (``dot``);
the command writes the result.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Hashable
from typing import Any

from markupsafe import Markup

from metah_py import __version__
from metah_py.analysis.render import (
    breakdown_cell,
    max_exec_cell,
    pct,
    policy_name,
    render_processor,
    response_cell,
    response_note,
    sensitivity_note,
    slack_cell,
    verdict_sentence,
    work_cap_note,
)
from metah_py.analysis.report import ModeReport, ProcessorReport, SystemReport
from metah_py.analysis.simulation import ModeRuns, ProcessorRun
from metah_py.analysis.verdict import Finding, describe
from metah_py.generate.dot import architecture_graph
from metah_py.generate.dotgraph import render_graph
from metah_py.generate.templates import html_environment
from metah_py.generate.timeline import check_summary, gantt_svg
from metah_py.lang.times import format_time_or as _t  # the one optional-time formatter
from metah_py.model import Mode, System

__all__ = ["COMPACT_MODES", "inline_svg", "render_report"]

COMPACT_MODES = 8
"""Above this many mode sections the report is compact: every mode keeps its verdict,
tables, simulated figures and explanations, but pictures are drawn only for the initial
mode of each application and for infeasible modes (the ones a reader opens); every other
mode says how its processes and nodes differ from the initial mode's, and which command
draws its own pictures. A 79-state translated robot is otherwise ~240 KB of SVG per state."""


def _skipped(mr: ModeRuns) -> str | None:
    if mr.jobs is None:
        return None
    return (f"Not simulated: {mr.jobs} jobs in the "
            f"{'horizon' if mr.horizon_ns else 'hyperperiod'}; use metah simulate "
            "--horizon for a shorter window.")


_PROLOGUE = re.compile(r"\A(?:\s|<\?xml[^>]*\?>|<!DOCTYPE[^>]*>|<!--.*?-->)*", re.S)
_METADATA = re.compile(r"<metadata>.*?</metadata>\s*", re.S)
_IDS = re.compile(r'(\bid=")([^"]+)(")|(url\(#)([^)]+)(\))|(href=")#([^"]+)(")')


def inline_svg(svg: str, prefix: str) -> Markup:
    """An SVG document as an element to inline into HTML: the XML prologue, doctype,
    leading comments and RDF metadata dropped, every id (and reference to one) prefixed
    so several SVGs can share a page. The SVG comes from Graphviz or the Gantt writer, which
    escape the text they draw."""
    body = _METADATA.sub("", _PROLOGUE.sub("", svg, count=1))

    def fix(m: re.Match[str]) -> str:
        if m.group(1):
            return f"{m.group(1)}{prefix}-{m.group(2)}{m.group(3)}"
        if m.group(4):
            return f"{m.group(4)}{prefix}-{m.group(5)}{m.group(6)}"
        return f"{m.group(7)}#{prefix}-{m.group(8)}{m.group(9)}"

    return Markup(_IDS.sub(fix, body))  # trusted: Graphviz / Gantt writer output


def _explanation(p: ProcessorReport) -> dict[str, list[list[str]]]:
    """The *Why* and *Advice* blocks of ``metah analyze`` for this processor, as items
    (each a list of lines: the item, then its details). Taken from the text renderer so
    the report and the command line always say the same thing."""
    blocks: dict[str, list[list[str]]] = {"why": [], "advice": []}
    current: list[list[str]] | None = None
    for line in render_processor(p):
        if line == "  Why:":
            current = blocks["why"]
        elif line == "  Advice:":
            current = blocks["advice"]
        elif current is None:
            continue
        elif line.startswith("      ") and current:
            current[-1].append(line.strip())
        elif line.startswith("    "):
            text = line.strip()
            current.append([text[:1].upper() + text[1:]])
        else:
            current = None  # the next block (connections, flows)
    return blocks


def _processor(p: ProcessorReport, run: ProcessorRun | None) -> dict[str, Any]:
    sim = {s.task: s for s in run.result.stats} if run is not None else {}
    rows = []
    for x in p.processes:
        st = sim.get(x.name)
        rows.append({
            "name": x.name, "period": _t(x.period_ns), "deadline": _t(x.deadline_ns),
            "exec": _t(x.execution_time_ns), "effective": _t(x.effective_execution_time_ns),
            "priority": "-" if x.priority is None else str(x.priority),
            "response": response_cell(x),
            "slack": slack_cell(x),
            "max_exec": max_exec_cell(x),
            "observed": "-" if st is None or st.max_response_ns is None
            else _t(st.max_response_ns),
            "misses": "-" if st is None else str(st.misses),
            "ok": x.schedulable,
        })
    conns = []
    for b in p.connections:
        c = b.connection
        if b.queue_needed is not None or b.queue_declared is not None:
            buf = f"queue {b.queue_needed if b.queue_needed is not None else 'unbounded'} needed"
            if b.queue_declared is not None:
                buf += f", {b.queue_declared} declared"
            if b.overflow_policy is not None:
                buf += f" ({b.overflow_policy.value})"
        else:
            buf = ("unbounded slots" if b.slots is None
                   else f"{b.slots} slot{'s' if b.slots != 1 else ''}")
        conns.append({
            "label": f"{c.src_process}.{c.src_port} \u2192 {c.dst_process}.{c.dst_port}",
            "timing": c.timing.value, "sampling": b.sampling.value,
            "ratio": f"{b.ratio_num}:{b.ratio_den}", "buffer": buf,
            "ages": f"{_t(b.min_age_ns)} .. {_t(b.max_age_ns)}"
            + ("" if b.exact_age else " (bounds)"),
            "deterministic": b.deterministic, "overflow": b.overflow,
        })
    flows = []
    for f in p.flows:
        flows.append({
            "name": f.flow.name,
            "latency": f"{_t(f.min_latency_ns)} .. {_t(f.latency_ns)}"
            + ("" if f.reaction_exact else " (bounds)"),
            "age": f"{_t(f.min_age_ns)} .. {_t(f.max_age_ns)}"
            + ("" if f.age_exact else " (bounds)"),
            "required": "-" if f.required_ns is None else _t(f.required_ns),
            "required_age": "-" if f.required_age_ns is None else _t(f.required_age_ns),
            "met": f.met,
        })
    check = None
    if run is not None:
        if run.check.ok:
            check = f"Simulation of {_t(run.result.horizon_ns)}: {check_summary(run)}."
        else:
            check = "Simulation CONTRADICTS the analysis: " + check_summary(run)
    return {
        "name": p.name,
        "policy": policy_name(p.policy),
        "utilization": pct(p.utilization.utilization),
        "breakdown": breakdown_cell(p),
        "verdict": verdict_sentence(p),
        "feasible": p.feasible,
        "rows": rows,
        "response_note": " ".join(n for n in (response_note(p), work_cap_note(p),
                                              sensitivity_note(p)) if n)
        or None,
        "explanation": None if p.feasible else _explanation(p),
        "connections": conns,
        "flows": flows,
        "check": check,
        "check_ok": run is None or run.check.ok,
    }


def _anchor(*parts: str) -> str:
    return "-".join(re.sub(r"[^A-Za-z0-9_]", "_", p) for p in parts)


def render_report(system: System, model_path: str, report: SystemReport,
                  sims: list[ModeRuns], svg: Callable[[str], str] | None) -> str:
    """The HTML text. ``svg`` renders DOT text to SVG (``None``: Graphviz missing, the
    diagrams are left out with a note)."""
    sim_of = {(m.app, m.mode): m for m in sims}
    apps = {a.name: a for a in system.applications}
    sections = []
    drawn: dict[Hashable, dict[str, str]] = {}  # what a picture shows -> where it is drawn
    tables: dict[str, dict[str, str]] = {}  # a processor's figures -> where they stand
    compact = sum(len(a.modes) for a in report.applications) > COMPACT_MODES
    for a in report.applications:
        app = apps[a.name]
        decl = {m.name: m for m in app.modes}
        initial = next((m for m in app.modes if m.initial), None)
        for mrep in a.modes:
            mode = decl.get(mrep.name, Mode(mrep.name, initial=True))
            mr = sim_of.get((a.name, mrep.name))
            runs = {r.processor: r for r in mr.runs} if mr is not None else {}
            draw = not compact or mode.initial or not mrep.feasible
            sections.append(_section(system, app.name, mode, mrep, mr, runs,
                                     svg if draw else None, drawn, draw=draw,
                                     model_path=model_path,
                                     against=None if draw or initial is None else initial,
                                     tables=tables if compact else None))
    verdict = report.verdict
    multi = len(sections) > 1 or any(m.name != "default" for a in report.applications
                                     for m in a.modes)

    def line(f: Finding) -> str:
        return (f"{f.application}, mode {f.mode}: " if multi else "") + describe(f)

    n = len(verdict.reasons)
    summary = ("Feasible: every requirement holds" if verdict.ok
               else f"Infeasible: {n} requirement{'s do' if n != 1 else ' does'} not hold")
    tpl = html_environment().get_template("report.html.j2")
    return tpl.render(
        title=f"metah report: {model_path}",
        model=model_path,
        version=__version__,
        feasible=verdict.ok,
        summary=summary,
        reasons=[line(f) for f in verdict.reasons],
        warnings=[line(f) for f in verdict.warnings],
        sections=sections,
        graphviz=svg is not None,
        compact=compact,
    )


def _section(system: System, app_name: str, mode: Mode, mrep: ModeReport,
             mr: ModeRuns | None, runs: dict[str, ProcessorRun],
             svg: Callable[[str], str] | None,
             drawn: dict[Hashable, dict[str, str]], *, draw: bool = True,
             model_path: str = "", against: Mode | None = None,
             tables: dict[str, dict[str, str]] | None = None) -> dict[str, Any]:
    """One mode's section. A picture equal to one already drawn (``drawn``) is referenced
    instead of drawn again: the same active processes and nodes give the same analysed
    architecture; the same task sets over the same horizon give the same schedule
    (translated missions have many FSA states that differ in no node). With ``tables``
    (compact reports), a processor whose figures (tables, simulated figures, verdict,
    explanation) equal those shown in an earlier mode keeps its heading and verdict and
    points to them: in a team model a robot's state change leaves the other robots'
    processors as they were, and their tables were most of the page."""
    anchor = _anchor(app_name, mrep.name)
    here = {"anchor": anchor, "mode": mrep.name}
    diagram = None
    diagram_ref = None
    if svg is not None:
        app = next(x for x in system.applications if x.name == app_name)
        key: Hashable = ("architecture", app_name,
                         None if mode.processes is None else frozenset(mode.processes),
                         frozenset(mode.nodes))
        if key in drawn:
            diagram_ref = drawn[key]
        else:
            drawn[key] = here
            dot = render_graph(architecture_graph(system, app, mode, mrep),
                               "architecture.dot.j2")
            diagram = inline_svg(svg(dot), f"arch-{anchor}")
    gantt = None
    gantt_ref = None
    if draw and mr is not None and mr.runs:
        key = ("schedule", tuple((r.processor, r.taskset, r.result.horizon_ns)
                                 for r in mr.runs))
        if key in drawn:
            gantt_ref = drawn[key]
        else:
            drawn[key] = here
            gantt = inline_svg(gantt_svg(list(mr.runs), f"{app_name}, mode {mrep.name}: "
                                         "simulated schedule"), f"gantt-{anchor}")
    return {
        "diagram_ref": diagram_ref,
        "gantt_ref": gantt_ref,
        "anchor": anchor,
        "app": app_name,
        "mode": mrep.name,
        "initial": mrep.initial,
        "feasible": mrep.feasible,
        "processors": [_shared(_processor(p, runs.get(p.name)), here, tables)
                       for p in mrep.processors],
        "diagram": diagram,
        "gantt": gantt,
        "gantt_note": None if mr is None else _skipped(mr),
        "undrawn": None if draw else _undrawn(system, app_name, mode, against, model_path),
    }


def _shared(proc: dict[str, Any], here: dict[str, str],
            tables: dict[str, dict[str, str]] | None) -> dict[str, Any]:
    """A processor's entry as shown: its own anchor, and (``tables`` given) a reference
    instead of the tables when an earlier mode shows exactly the same figures."""
    proc.update(anchor=f'{here["anchor"]}-{_anchor(proc["name"])}', same_as=None)
    if tables is None:
        return proc
    key = repr(sorted((k, v) for k, v in proc.items() if k not in ("anchor", "same_as")))
    seen = tables.get(key)
    if seen is None:
        tables[key] = {"anchor": proc["anchor"], "mode": here["mode"]}
        return proc
    return {k: proc[k] for k in ("name", "policy", "utilization", "breakdown", "verdict",
                                 "feasible", "anchor")} | {"same_as": seen}


def _active(system: System, app_name: str, mode: Mode) -> set[str]:
    """The processes and ``process.node``s active in a mode."""
    app = next(a for a in system.applications if a.name == app_name)
    procs = app.processes if mode.processes is None else mode.processes
    listed = {p for p, _ in mode.nodes}
    by_name = {p.name: p for p in system.processes}
    out = set(procs)
    for p in procs:
        proc = by_name.get(p)
        if proc is None:
            continue
        if p in listed:
            out |= {f"{p}.{n}" for q, n in mode.nodes if q == p}
        else:
            out |= {f"{p}.{n.name}" for n in proc.nodes or ()}
    return out


def _undrawn(system: System, app_name: str, mode: Mode, against: Mode | None,
             model_path: str) -> dict[str, Any]:
    """What a compact report says instead of a mode's pictures: how it differs from the
    initial mode, and the commands that draw it."""
    out: dict[str, Any] = {
        "command": f"metah report {model_path} --mode {mode.name} -o {mode.name}.html",
        "against": None, "added": [], "removed": []}
    if against is not None:
        now, then = _active(system, app_name, mode), _active(system, app_name, against)
        out.update(against=against.name, against_anchor=_anchor(app_name, against.name),
                   added=sorted(now - then), removed=sorted(then - now))
    return out
