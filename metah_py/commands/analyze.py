"""``metah analyze MODEL``: exact schedulability analysis per application, mode and
processor, led by the verdict of the whole analysis (:mod:`metah_py.analysis.verdict`),
then the model's constraints and harmonic clauses (:mod:`metah_py.synth.requirements`).
Exit status 0 every requirement holds, 3 some requirement does not (an infeasible
processor, a violated flow latency, a queue that loses events the model does not allow
to lose, a violated constraint), 1 model errors, 2 usage errors.

A model with free choices (``metah synthesize``) is analysed at its worst case when one
exists (every free period at its shortest, see :func:`metah_py.synth.determine.worst_case`);
otherwise analyze lists what is free and exits 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from metah_py import codes
from metah_py.analysis.report import to_json
from metah_py.analysis.system import SENSITIVITY_DEFAULT_MAX_PROCESSES, AnalysisConfig
from metah_py.commands.common import EXIT_OK, EXIT_VERDICT_FALSE, check_modes, load_model
from metah_py.commands.summary import analyse_with_progress, render
from metah_py.synth.determine import free_items, worst_case
from metah_py.synth.render import render_free, render_requirements
from metah_py.synth.report import requirement_dims, requirements_json


def add_parser(sub: Any) -> None:
    p = sub.add_parser("analyze", help="schedulability analysis with explanations")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--mode", action="append", dest="modes", metavar="MODE",
                   help="analyse only this mode (repeatable)")
    view = p.add_mutually_exclusive_group()
    view.add_argument("-q", "--quiet", dest="view", action="store_const", const="quiet",
                      help="text: the verdict and its reasons only")
    view.add_argument("--summary", dest="view", action="store_const", const="summary",
                      help="text: the verdict, then one line per mode and processor")
    view.add_argument("-v", "--verbose", dest="view", action="store_const",
                      const="verbose", help="text: every mode in full (the default "
                      "for models with few modes; with many: the summary and what fails)")
    sens = p.add_mutually_exclusive_group()
    sens.add_argument("--no-sensitivity", action="store_true",
                      help="skip the per-process sensitivity analysis")
    sens.add_argument("--sensitivity", action="store_true",
                      help="compute the per-process sensitivity on every processor (by "
                      f"default only on processors of at most "
                      f"{SENSITIVITY_DEFAULT_MAX_PROCESSES} processes); progress on a "
                      "terminal")
    p.add_argument("--isolation", choices=("process", "none"), default="process",
                   help="how 'metah run' executes the model: 'process' (one OS process per "
                   "rate group, fully preemptive; default) or 'none' (one interpreter, "
                   "preemption between nodes only: limited-preemptive analysis)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    system = load_model(args.file, "analyse", allow_free=True)
    if isinstance(system, int):
        return system
    bad = check_modes("analyze", system, args.modes, args.file)
    if bad is not None:
        return bad
    free = [it for app in system.applications for it in free_items(system, app)]
    if free:
        worst, reasons = worst_case(system)
        if worst is None:
            sys.stderr.write(render_free(free))
            sys.stderr.write(
                f"{free[0].span}: error: the model has free choices and no single worst case "
                f"({'; '.join(reasons)}); run 'metah synthesize {args.file}' to choose them "
                f"[{codes.FREE_MODEL}]\n")
            return 1
        system = worst
    from metah_py.synth.requirements import check_requirements

    report = analyse_with_progress(system, AnalysisConfig(
        modes=tuple(args.modes) if args.modes else None,
        sensitivity=not args.no_sensitivity,
        sensitivity_max_processes=None if args.sensitivity else
        SENSITIVITY_DEFAULT_MAX_PROCESSES,
        preemption="nodes" if args.isolation == "none" else "full",
    ))
    reqs = check_requirements(system, report)
    ok = report.verdict.ok and all(r.holds for r in reqs)
    if args.format == "json":
        doc = to_json(report)
        doc["requirements"] = requirements_json(reqs)
        doc["free"] = [{"kind": it.kind, "name": it.name, "domain": it.domain,
                        "line": it.span.line} for it in free]
        doc["worst_case"] = bool(free)
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        if free:
            sys.stdout.write(render_free(free))
            sys.stdout.write("Analysed at the worst case: every free period at its shortest "
                             "(feasible there means feasible for every choice).\n\n")
        sys.stdout.write(render(report, args.view or "default"))
        if args.view != "quiet" or not all(r.holds for r in reqs):
            sys.stdout.write(render_requirements(reqs, requirement_dims(system)))
    return EXIT_OK if ok else EXIT_VERDICT_FALSE
