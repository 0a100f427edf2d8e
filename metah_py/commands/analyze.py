"""``metah analyze MODEL``: exact schedulability analysis per application, mode and
processor. Exit status 0 all feasible, 3 some processor infeasible, 1 model errors."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from metah_py.analysis.render import render_text
from metah_py.analysis.report import to_json
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.commands.common import check_modes, load_model


def add_parser(sub: Any) -> None:
    p = sub.add_parser("analyze", help="schedulability analysis with explanations")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--mode", action="append", dest="modes", metavar="MODE",
                   help="analyse only this mode (repeatable)")
    p.add_argument("--no-sensitivity", action="store_true",
                   help="skip the per-process sensitivity analysis")
    p.add_argument("--isolation", choices=("process", "none"), default="process",
                   help="how 'metah run' executes the model: 'process' (one OS process per "
                   "rate group, fully preemptive; default) or 'none' (one interpreter, "
                   "preemption between nodes only: limited-preemptive analysis)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    system = load_model(args.file, "analyse")
    if isinstance(system, int):
        return system
    bad = check_modes("analyze", system, args.modes, args.file)
    if bad is not None:
        return bad
    report = analyse_system(system, AnalysisConfig(
        modes=tuple(args.modes) if args.modes else None,
        sensitivity=not args.no_sensitivity,
        preemption="nodes" if args.isolation == "none" else "full",
    ))
    if args.format == "json":
        sys.stdout.write(json.dumps(to_json(report), indent=2) + "\n")
    else:
        sys.stdout.write(render_text(report))
    return 0 if report.feasible else 3
