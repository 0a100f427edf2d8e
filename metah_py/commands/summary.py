"""Readable analysis output for models with many modes (``metah analyze``).

A translated MissionLab robot has one mode per FSA state: 79 modes printed in full are
thousands of lines. The views here put what a user needs first:

- ``--quiet``: the verdict and its reasons only;
- ``--summary``: the verdict, then one line per mode and processor;
- the default: in full for a model with few modes (as always); for many modes the
  verdict, the summary table, and the details of what fails only;
- ``--verbose``: everything, for every mode.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from metah_py.analysis.render import policy_name, render_mode, render_text, render_verdict
from metah_py.analysis.report import ModeReport, SystemReport
from metah_py.analysis.system import AnalysisConfig
from metah_py.analysis.verdict import mode_verdict, pct
from metah_py.lang.times import format_time
from metah_py.model import System

if TYPE_CHECKING:
    from metah_py.analysis.simulation import ProcessorRun

MANY_MODES = 4
"""Above this many modes, the default output is the summary plus what fails."""

VIEWS = ("quiet", "summary", "default", "verbose")


def mode_count(report: SystemReport) -> int:
    return sum(len(a.modes) for a in report.applications)


def summary_lines(report: SystemReport) -> list[str]:
    """One line per analysed (application, mode, processor): processes, utilization,
    verdict (``feasible``, or ``INFEASIBLE`` and the first reason)."""
    multi_app = len(report.applications) > 1
    rows = [["mode", "processor", "policy", "processes", "utilization", "verdict"]]
    for a in report.applications:
        for m in a.modes:
            name = f"{a.name}/{m.name}" if multi_app else m.name
            if not m.processors:
                rows.append([name, "-", "-", "0", "-", "nothing active"])
            v = mode_verdict(a.name, m)
            for p in m.processors:
                if p.feasible:
                    verdict = "feasible" if v.ok else "schedulable (see below)"
                else:
                    misses = sum(1 for x in p.processes if not x.schedulable)
                    verdict = f"INFEASIBLE ({misses} miss{'es' if misses != 1 else ''})"
                rows.append([name, p.name, policy_name(p.policy), str(len(p.processes)),
                             pct(p.utilization.utilization), verdict])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    out = []
    for k, r in enumerate(rows):
        out.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        if k == 0:
            out.append("  ".join("-" * w for w in widths))
    return out


def _failing(a: str, m: ModeReport) -> bool:
    return not mode_verdict(a, m).ok


def render(report: SystemReport, view: str = "default") -> str:
    """The analysis as text in one of :data:`VIEWS`."""
    if view == "verbose" or (view == "default" and mode_count(report) <= MANY_MODES):
        return render_text(report)
    lines = render_verdict(report)
    if view == "quiet":
        return "\n".join(lines) + "\n"
    lines += ["", *summary_lines(report)]
    if view == "default":
        multi = len(report.applications) > 1 or any(
            len(a.modes) > 1 or (a.modes and a.modes[0].name != "default")
            for a in report.applications)
        bad = [(a.name, m) for a in report.applications for m in a.modes
               if _failing(a.name, m)]
        if bad:
            lines += ["", f"Details of the {len(bad)} mode{'s' if len(bad) != 1 else ''} "
                          "where a requirement does not hold:", ""]
            for app, m in bad:
                lines += render_mode(app, m, multi)
        n = mode_count(report) - len(bad)
        if n:
            lines += ["", f"(details of the other {n} mode{'s' if n != 1 else ''}: "
                          "--verbose)"]
    return "\n".join(lines).rstrip() + "\n"


def analyse_with_progress(system: System, config: AnalysisConfig,
                          label: str = "analysing") -> SystemReport:
    """:func:`~metah_py.analysis.system.analyse_system` with a progress line on a
    terminal (:mod:`metah_py.progress`): the mode being analysed and, on a big processor,
    how many processes have their sensitivity settled. One call, so modes that share a
    task set still share its analysis; the same report."""
    from dataclasses import replace

    from metah_py.analysis.system import DEFAULT_MODE, analyse_system
    from metah_py.progress import enabled, progress

    if not enabled(sys.stderr):
        return analyse_system(system, config)
    todo = [(app, m) for app in system.applications for m in (app.modes or (DEFAULT_MODE,))
            if config.modes is None or m.name in config.modes]
    with progress(label, len(todo)) as bar:
        current: list[str] = []

        def on_mode(name: str) -> None:
            if current:
                bar.advance(1)
            current[:] = [name]
            bar.advance(0, name)

        def on_sensitivity(cpu: str, done: int, total: int) -> None:
            if total >= SENSITIVITY_PROGRESS_MIN:
                bar.advance(0, f"{current[0] if current else ''} {cpu}: sensitivity "
                               f"{done}/{total}")

        report = analyse_system(system, replace(config, on_mode=on_mode,
                                                on_sensitivity=on_sensitivity))
        if current:
            bar.advance(1)
    return report


SENSITIVITY_PROGRESS_MIN = 100
"""Processors with at least this many processes show their sensitivity count."""


def simulate_lines(runs: list[ProcessorRun], view: str) -> str:
    """``metah simulate --summary`` (one line per mode and processor) or ``--quiet`` (one
    line in all)."""
    misses = sum(r.result.misses for r in runs)
    jobs = sum(r.result.jobs_simulated for r in runs)
    ok = all(r.check.ok for r in runs)
    modes = len({(r.app, r.mode) for r in runs})
    total = (f"{modes} mode{'s' if modes != 1 else ''}, {len(runs)} processor schedule"
             f"{'s' if len(runs) != 1 else ''}, {jobs} jobs: "
             f"{'no deadline missed' if not misses else f'{misses} deadline misses'}; "
             f"cross-check {'OK' if ok else 'FAILED'}")
    if view == "quiet":
        return total + "\n"
    rows = [["mode", "processor", "horizon", "jobs", "misses", "cross-check"]]
    multi_app = len({r.app for r in runs}) > 1
    for r in runs:
        rows.append([f"{r.app}/{r.mode}" if multi_app else r.mode, r.processor,
                     format_time(r.result.horizon_ns), str(r.result.jobs_simulated),
                     str(r.result.misses) if not r.result.misses
                     else f"{r.result.misses} MISS",
                     "OK" if r.check.ok else "FAILED"])
    widths = [max(len(x[i]) for x in rows) for i in range(len(rows[0]))]
    out = []
    for k, row in enumerate(rows):
        out.append("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        if k == 0:
            out.append("  ".join("-" * w for w in widths))
    return "\n".join([*out, "", total]) + "\n"
