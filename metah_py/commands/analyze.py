"""``metah analyze MODEL``: exact schedulability analysis per application, mode and
processor, led by the verdict of the whole analysis (:mod:`metah_py.analysis.verdict`).
Exit status 0 every requirement holds, 3 some requirement does not (an infeasible
processor, a violated flow latency, a queue that loses events the model does not allow
to lose), 1 model errors, 2 usage errors."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from metah_py.analysis.render import render_text
from metah_py.analysis.report import to_json
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.commands.common import EXIT_OK, EXIT_VERDICT_FALSE, check_modes, load_model


def add_parser(sub: Any) -> None:
    p = sub.add_parser("analyze", help="schedulability analysis with explanations")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--mode", action="append", dest="modes", metavar="MODE",
                   help="analyse only this mode (repeatable)")
    p.add_argument("--no-sensitivity", action="store_true",
                   help="skip the per-process sensitivity analysis")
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
    ))
    if args.format == "json":
        sys.stdout.write(json.dumps(to_json(report), indent=2) + "\n")
    else:
        sys.stdout.write(render_text(report))
    return EXIT_OK if report.verdict.ok else EXIT_VERDICT_FALSE
