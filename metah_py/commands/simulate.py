"""``metah simulate MODEL``: the exact event-driven schedule simulator on every processor
of a mode, cross-checked against the analysis.

::

    metah simulate MODEL [--mode M] [--horizon T] [--format text|json]
                   [--exec worst|best|random] [--releases periodic|sporadic] [--seed N]
                   [--trace F.json] [--gantt F.svg]
    metah simulate MODEL --modes A,B,... --at T1,... | --mode-events F.json
                   [--horizon T] [--format text|json] [--trace F.json] [--gantt F.svg]

Default mode: each application's initial mode; default horizon: the hyperperiod
(``O_max + 2H`` with offsets). The task sets are the analysis' own, overheads included.
Default run: every job at its worst-case execution time, strictly periodic releases;
``--exec best|random`` and ``--releases sporadic`` (seeded by ``--seed``) vary them, and
the cross-check then demands only observed <= analysed. Flows are replayed on the
simulated jobs: observed latency and data age beside the analysed bounds.

Exit status: 0 no deadline missed and the cross-check holds; 3 some deadline missed
(as the analysis predicts); 4 the cross-check failed -- the simulator saw a response
above the analysed worst case, or (synchronous fixed priority, implicit deadlines) not
equal to it, or missed a deadline the analysis says is met (or the reverse): a bug in
metah-py, reported loudly on stderr; 1 model errors or output not writable; 2 usage
errors (unknown mode, bad horizon).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from fractions import Fraction
from pathlib import Path
from typing import Any

from metah_py import codes, exit_status
from metah_py.analysis.render import policy_name, response_cell, text_table
from metah_py.analysis.simulation import (
    EXEC_CHOICES,
    RELEASE_CHOICES,
    ProcessorRun,
    SimOptions,
    mode_jobs,
    simulate_system,
)
from metah_py.analysis.system import DEFAULT_MODE
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_OK,
    EXIT_USAGE,
    distinct_outputs,
    known_modes,
    load_model,
    positive_time,
    write_files,
)
from metah_py.generate.timeline import check_summary, chrome_trace, gantt_svg, run_json
from metah_py.lang.times import format_time, format_time_or
from metah_py.model import Application, Mode, System

EXIT_MISSES, EXIT_MISMATCH = exit_status.VERDICT_FALSE, exit_status.MISMATCH
MAX_JOBS = 5_000_000
"""Refuse (usage error) to simulate more jobs than this without an explicit horizon."""


def add_parser(sub: Any) -> None:
    p = sub.add_parser("simulate", help="simulate the schedule and cross-check the analysis")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--mode", action="append", dest="modes", metavar="MODE",
                   help="mode to simulate (repeatable; default: the initial mode)")
    p.add_argument("--horizon", metavar="TIME",
                   help="simulated time, e.g. '2 s' (default: the hyperperiod)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--exec", dest="execution", choices=EXEC_CHOICES, default="worst",
                   help="execution time of each job: the worst case (default), the best "
                   "case, or drawn from best..worst (seeded)")
    p.add_argument("--releases", choices=RELEASE_CHOICES, default="periodic",
                   help="periodic (default) or sporadic: seeded inter-arrival times of "
                   "at least the period")
    p.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of --exec random and --releases sporadic (default 0)")
    view = p.add_mutually_exclusive_group()
    view.add_argument("-q", "--quiet", dest="view", action="store_const", const="quiet",
                      help="text: one line for the whole simulation")
    view.add_argument("--summary", dest="view", action="store_const", const="summary",
                      help="text: one line per mode and processor")
    p.add_argument("--trace", metavar="F.json", type=Path,
                   help="write a Chrome trace (opens in Perfetto / chrome://tracing)")
    p.add_argument("--gantt", metavar="F.svg", type=Path, help="write a Gantt chart (SVG)")
    from metah_py.commands.simulate_modes import add_arguments

    add_arguments(p)
    p.set_defaults(run=run)


def _err(message: str) -> None:
    sys.stderr.write(f"metah simulate: error: {message}\n")


def select_modes(system: System, modes: list[str] | None
                 ) -> list[tuple[Application, Mode]] | str:
    """(application, mode) pairs to simulate (each requested mode, in the order given;
    by default the initial mode), or an error message (unknown mode)."""
    if modes:
        known = known_modes(system)
        unknown = [m for m in modes if m not in known]
        if unknown:
            return (f"no mode {', '.join(unknown)} in the model (modes: "
                    f"{', '.join(sorted(known))}) [{codes.UNKNOWN_MODE}]")
    out: list[tuple[Application, Mode]] = []
    for app in system.applications:
        if not modes:
            out.append((app, app.initial_mode or DEFAULT_MODE))
            continue
        for name in dict.fromkeys(modes):  # repeated names once, in the order given
            if not app.modes and name == "default":
                out.append((app, DEFAULT_MODE))
            out.extend((app, m) for m in app.modes if m.name == name)
    return out


def run(args: argparse.Namespace) -> int:
    horizon = positive_time("simulate", "--horizon", args.horizon)
    distinct_outputs("simulate", {"--trace": args.trace, "--gantt": args.gantt}, (args.file,))
    from metah_py.commands.simulate_modes import check_exclusive, parse_sequence, run_sequence

    sequence = parse_sequence(args)
    if sequence is not None:
        bad_combination = check_exclusive(args)
        if bad_combination is not None:
            return bad_combination
    system = load_model(args.file, "simulate")
    if isinstance(system, int):
        return system
    if sequence is not None:
        return run_sequence(args, system, *sequence)
    selected = select_modes(system, args.modes)
    if isinstance(selected, str):
        _err(selected)
        return EXIT_USAGE
    too_big = _too_big(system, selected, horizon)
    if too_big is not None:
        _err(too_big)
        return EXIT_USAGE
    from metah_py.progress import progress

    options = SimOptions(args.execution, args.releases, args.seed)
    has_flows = any(app.flows for app, _ in selected)
    with progress("simulating", total=len(selected)) as bar:
        modes = simulate_system(system, selected, horizon,
                                record=bool(args.trace or args.gantt or has_flows),
                                on_mode=lambda name: bar.advance(item=f"mode {name}"),
                                options=options)
    runs = [r for m in modes for r in m.runs]
    files: dict[Path, str | bytes] = {}
    if args.trace:
        files[args.trace] = json.dumps(chrome_trace(runs), indent=1) + "\n"
    if args.gantt:
        files[args.gantt] = gantt_svg(runs, f"metah simulate {Path(args.file).name}")
    if files and write_files("metah simulate", files) != EXIT_OK:
        return EXIT_ERRORS
    if args.format == "json":
        sys.stdout.write(json.dumps(to_json(args.file, runs), indent=2) + "\n")
    elif args.view:
        from metah_py.commands.summary import simulate_lines

        sys.stdout.write(simulate_lines(runs, args.view))
    else:
        sys.stdout.write(render_text(runs))
    bad = [r for r in runs if not r.check.ok]
    for r in bad:
        sys.stderr.write(f"metah simulate: CROSS-CHECK FAILED on {r.app}, mode {r.mode}, "
                         f"processor {r.processor}: the simulation contradicts the "
                         "analysis (a bug in metah-py; please report it with this model)\n")
        for prob in r.check.problems:
            sys.stderr.write(f"metah simulate:   {prob}\n")
    if bad:
        return EXIT_MISMATCH
    return EXIT_MISSES if any(r.result.misses for r in runs) else EXIT_OK


def _too_big(system: System, selected: list[tuple[Application, Mode]],
             horizon: int | None) -> str | None:
    """The usage error when one processor of the selected modes would release more than
    :data:`MAX_JOBS` jobs (checked before anything is analysed)."""
    for app, mode in selected:
        for cpu, (ts, n) in mode_jobs(system, app, mode, horizon).items():
            if n > MAX_JOBS:
                return (f"{app.name}, mode {mode.name}, processor {cpu}: the "
                        f"{'horizon' if horizon else 'hyperperiod'} "
                        f"{format_time(horizon or ts.hyperperiod_ns)} holds {n} jobs (more "
                        f"than {MAX_JOBS}); give a shorter --horizon")
    return None


def to_json(path: str, runs: list[ProcessorRun]) -> dict[str, Any]:
    apps: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in runs:
        apps.setdefault((r.app, r.mode), []).append(run_json(r))
    return {
        "schema": "metah-simulate/1",
        "model": path,
        "applications": [{"name": a, "mode": m, "processors": ps}
                         for (a, m), ps in apps.items()],
        "misses": sum(r.result.misses for r in runs),
        "cross_check_ok": all(r.check.ok for r in runs),
        "options": _options_json(runs[0].options if runs else SimOptions()),
    }


def _options_json(o: SimOptions) -> dict[str, Any]:
    return {"exec": o.execution, "releases": o.releases, "seed": o.seed}


def render_text(runs: list[ProcessorRun]) -> str:
    lines: list[str] = []
    for r in runs:
        res = r.result
        release = "synchronous release" if r.synchronous else "declared offsets"
        hz = format_time(res.horizon_ns)
        if r.default_horizon:
            hz += " (hyperperiod)" if r.synchronous else " (max offset + 2 hyperperiods)"
        lines.append(f"{r.app}, mode {r.mode}: processor {r.processor} "
                     f"({policy_name(r.scheduling)}), {release}")
        lines.append(f"  horizon {hz}, {res.jobs_simulated} jobs simulated, stopped at "
                     f"{format_time(res.end_ns)}")
        if not r.options.is_default:
            lines.append(f"  {r.options.describe()}")
        analysed = {p.name: p for p in r.analysis.processes}
        head = ["process", "jobs", "worst response", "mean response", "analysed", "deadline",
                "misses"]
        rows = [head]
        for st in res.stats:
            a = analysed[st.task]
            mean = None if st.mean_response_ns is None else math.floor(
                st.mean_response_ns + Fraction(1, 2))
            rows.append([st.task, str(st.jobs), format_time_or(st.max_response_ns, "-"),
                         format_time_or(mean, "-"),
                         response_cell(a),
                         format_time(a.deadline_ns),
                         str(st.misses) if not st.misses else f"{st.misses} MISS"])
        lines.extend(text_table(rows, "    "))
        lines.extend(_flow_lines(r))
        verdict = "OK" if r.check.ok else "FAILED"
        if r.check.ok:
            lines.append(f"  Cross-check: {check_summary(r)}: {verdict}")
        else:
            lines.append(f"  Cross-check: {verdict} -- {check_summary(r)}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _flow_lines(r: ProcessorRun) -> list[str]:
    """The flows of this processor: observed latency and data age beside the bounds."""
    if not r.flows:
        return []
    head = ["flow", "chains", "latency", "analysed", "data age", "analysed"]
    rows = [head]
    for f in r.flows:
        rows.append([f.name, str(f.chains), format_time_or(f.observed_latency_max_ns, "-"),
                     format_time_or(f.analysed_latency_ns, "unbounded"),
                     format_time_or(f.observed_age_max_ns, "-"),
                     format_time_or(f.analysed_age_ns, "unbounded")])
    out = ["  Flows (observed maximum, analysed bound):", *text_table(rows, "    ")]
    out.extend(f"    {f.name}: not compared ({f.note})" for f in r.flows if not f.compared)
    return out
