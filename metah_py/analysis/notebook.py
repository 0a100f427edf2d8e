"""Analysis results in Jupyter: ``_repr_html_`` of :class:`~metah_py.analysis.report.
SystemReport` and :class:`~metah_py.analysis.report.ProcessorReport` (a notebook shows
the verdict and the per-processor tables of ``metah analyze`` / ``metah report``).

Strings out, escaped: names come from models.
"""

from __future__ import annotations

from html import escape

from metah_py.analysis.render import (
    breakdown_cell,
    max_exec_cell,
    policy_name,
    render_verdict,
    response_cell,
    slack_cell,
    verdict_sentence,
)
from metah_py.analysis.report import ProcessorReport, SystemReport
from metah_py.analysis.verdict import pct
from metah_py.lang.times import format_time

_HEAD = ("process", "period", "deadline", "exec", "effective", "prio", "response", "slack",
         "max exec", "ok")


def _t(ns: int | None) -> str:
    return "unbounded" if ns is None else format_time(ns)


def processor_html(p: ProcessorReport, title: str = "") -> str:
    rows = []
    for x in p.processes:
        cells = (x.name, _t(x.period_ns), _t(x.deadline_ns), _t(x.execution_time_ns),
                 _t(x.effective_execution_time_ns),
                 "-" if x.priority is None else str(x.priority), response_cell(x),
                 slack_cell(x), max_exec_cell(x), "yes" if x.schedulable else "MISS")
        style = "" if x.schedulable else ' style="color:#b00020;font-weight:bold"'
        rows.append(f"<tr{style}>" + "".join(f"<td>{escape(c)}</td>" for c in cells)
                    + "</tr>")
    head = "".join(f"<th>{h}</th>" for h in _HEAD)
    caption = escape(f"{title}Processor {p.name} ({policy_name(p.policy)}): "
                     f"U = {pct(p.utilization.utilization)}, breakdown "
                     f"{breakdown_cell(p)}. {verdict_sentence(p)}")
    return (f"<table><caption style=\"text-align:left\">{caption}</caption>"
            f"<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")


def report_html(report: SystemReport) -> str:
    verdict = "<br>".join(escape(line) for line in render_verdict(report))
    ok = report.verdict.ok
    parts = [f"<div><p style=\"font-weight:bold;color:{'#1b5e20' if ok else '#b00020'}\">"
             f"{verdict}</p>"]
    multi = len(report.applications) > 1 or any(
        len(a.modes) > 1 or (a.modes and a.modes[0].name != "default")
        for a in report.applications)
    for a in report.applications:
        for m in a.modes:
            title = f"{a.name}, mode {m.name}: " if multi else ""
            for p in m.processors:
                parts.append(processor_html(p, title))
    parts.append("</div>")
    return "".join(parts)
