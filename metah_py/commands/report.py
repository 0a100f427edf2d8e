"""``metah report MODEL -o report.html``: one self-contained HTML report (verdicts, tables,
explanations and advice, buffers and flows, architecture diagram and simulated Gantt
chart per application and mode).

::

    metah report MODEL -o report.html [--mode M]... [--horizon T] [--sensitivity]

The per-process sensitivity (max exec) follows ``metah analyze``'s rule: computed on
processors of at most ``SENSITIVITY_DEFAULT_MAX_PROCESSES`` processes, on the others only
with ``--sensitivity`` (the processor's note says so).

Exit status: 0 written and every requirement holds; 3 written, some requirement does not
hold (as ``metah analyze``: the verdict leads the report); 4 written, but a simulation
contradicts the analysis (a bug; details on stderr); 1 model errors or output not
writable; 2 usage errors.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from metah_py.analysis.simulation import all_modes, simulate_system
from metah_py.analysis.system import SENSITIVITY_DEFAULT_MAX_PROCESSES, AnalysisConfig
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_MISMATCH,
    EXIT_OK,
    EXIT_VERDICT_FALSE,
    check_modes,
    distinct_outputs,
    load_model,
    positive_time,
    write_files,
)
from metah_py.generate.dotgraph import DotError, dot_program, run_dot
from metah_py.generate.report import render_report
from metah_py.lang.times import format_time

MAX_GANTT_JOBS = 200_000
"""Modes whose simulation would release more jobs are reported without a Gantt chart."""


def add_parser(sub: Any) -> None:
    p = sub.add_parser("report", help="self-contained HTML report with diagrams and Gantt")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="report.html")
    p.add_argument("--mode", action="append", dest="modes", metavar="MODE",
                   help="report only this mode (repeatable)")
    p.add_argument("--horizon", metavar="TIME",
                   help="simulated time of the Gantt charts (default: the hyperperiod)")
    p.add_argument("--sensitivity", action="store_true",
                   help="compute the per-process sensitivity on every processor (by "
                   f"default only on processors of at most "
                   f"{SENSITIVITY_DEFAULT_MAX_PROCESSES} processes, as analyze)")
    p.set_defaults(run=run)


def _err(message: str) -> None:
    sys.stderr.write(f"metah report: error: {message}\n")


def run(args: argparse.Namespace) -> int:
    horizon = positive_time("report", "--horizon", args.horizon)
    distinct_outputs("report", {"-o": args.output}, (args.file,))
    system = load_model(args.file, "report on")
    if isinstance(system, int):
        return system
    bad = check_modes("report", system, args.modes, args.file)
    if bad is not None:
        return bad
    modes = tuple(args.modes) if args.modes else None
    from metah_py.commands.summary import analyse_with_progress

    report = analyse_with_progress(system, AnalysisConfig(
        modes=modes, sensitivity=True,
        sensitivity_max_processes=None if args.sensitivity else
        SENSITIVITY_DEFAULT_MAX_PROCESSES))
    from metah_py.progress import progress

    selected = all_modes(system, modes)
    with progress("simulating", total=len(selected)) as bar:
        sims = simulate_system(system, selected, horizon, record=True, report=report,
                               max_jobs=MAX_GANTT_JOBS,
                               on_mode=lambda name: bar.advance(item=f"mode {name}"))
    program = dot_program()
    if program is None:
        sys.stderr.write("metah report: warning: Graphviz 'dot' not found; the report has no "
                         "architecture diagrams\n")

    def svg(text: str) -> str:
        return run_dot(text, "svg", program).decode("utf-8")

    try:
        html = render_report(system, args.file, report, sims, svg if program else None)
    except DotError as exc:
        _err(str(exc))
        return EXIT_ERRORS
    if write_files("metah report", {args.output: html}, list_paths=True) != EXIT_OK:
        return EXIT_ERRORS
    failed = [r for m in sims for r in m.runs if not r.check.ok]
    for r in failed:
        sys.stderr.write(f"metah report: CROSS-CHECK FAILED on {r.app}, mode {r.mode}, "
                         f"processor {r.processor} (horizon {format_time(r.result.horizon_ns)})"
                         ": " + "; ".join(r.check.problems) + "\n")
    if failed:
        return EXIT_MISMATCH
    return EXIT_OK if report.verdict.ok else EXIT_VERDICT_FALSE
