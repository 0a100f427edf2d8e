"""``metah simulate MODEL --modes a,b,c --at T1,T2`` (or ``--mode-events F.json``): one
run through a sequence of mode changes (:mod:`metah_py.analysis.sim_modes`), with the
protocol of the transient analysis, cross-checked against it; text, JSON, Chrome trace
and Gantt chart (requests, first new releases and completions marked)."""

from __future__ import annotations

import argparse
import json
import sys
from itertools import pairwise
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.analysis.mode_changes import ChangeStatus
from metah_py.analysis.render import policy_name, text_table
from metah_py.analysis.sim_modes import ChangeRun, SequenceRun, simulate_sequence
from metah_py.analysis.simulation import ProcessorRun
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_OK,
    EXIT_USAGE,
    UsageError,
    positive_time,
    write_files,
)
from metah_py.lang.times import TimeError, format_time, format_time_or, parse_time
from metah_py.model import Application, System

__all__ = ["parse_sequence", "run_sequence"]


def _usage(message: str, code: codes.Code = codes.USAGE) -> UsageError:
    return UsageError("simulate", f"{message} [{code}]")


def _time(text: str, what: str) -> int:
    try:
        value = parse_time(text.strip())
    except TimeError as exc:
        raise _usage(f"{what}: {exc}", exc.code) from None
    if value < 0:
        raise _usage(f"{what} must not be negative")
    return value


def parse_sequence(args: argparse.Namespace) -> tuple[list[str], list[int]] | None:
    """The mode sequence and request instants from ``--modes/--at`` or
    ``--mode-events`` (``None``: neither given). :class:`UsageError` when malformed."""
    if args.mode_events is not None:
        if args.mode_sequence or args.at:
            raise _usage("--mode-events replaces --modes and --at")
        try:
            doc = json.loads(Path(args.mode_events).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise _usage(f"--mode-events {args.mode_events}: {exc}") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("initial"), str) or \
                not isinstance(doc.get("events"), list):
            raise _usage('--mode-events: expected {"initial": MODE, "events": [{"at": '
                         'TIME, "mode": MODE}, ...]}')
        modes = [doc["initial"]]
        at: list[int] = []
        for k, ev in enumerate(doc["events"]):
            where = f"--mode-events events[{k}]"
            if not isinstance(ev, dict) or not isinstance(ev.get("mode"), str):
                raise _usage(f"{where}: needs \"mode\" and \"at\" (or \"at_ns\")")
            if isinstance(ev.get("at_ns"), int) and not isinstance(ev.get("at_ns"), bool):
                at.append(ev["at_ns"])
            elif isinstance(ev.get("at"), str):
                at.append(_time(ev["at"], where))
            else:
                raise _usage(f"{where}: needs \"at\" (a time such as \"25 ms\") or "
                             f"\"at_ns\" (an integer)")
            modes.append(ev["mode"])
    elif args.mode_sequence:
        modes = [m.strip() for m in args.mode_sequence.split(",")]
        if not args.at:
            raise _usage("--modes needs --at (one request instant per change)")
        at = [_time(t, "--at") for t in args.at.split(",")]
    elif args.at:
        raise _usage("--at needs --modes")
    else:
        return None
    if len(modes) < 2 or len(at) != len(modes) - 1:
        raise _usage(f"{len(modes)} modes need {max(0, len(modes) - 1)} request "
                     f"instant(s), got {len(at)}")
    if any(b <= a for a, b in pairwise(at)):
        raise _usage("the request instants must increase")
    return modes, at


def _apps(system: System, modes: list[str]) -> list[Application]:
    known = {m.name for a in system.applications for m in a.modes}
    unknown = [m for m in dict.fromkeys(modes) if m not in known]
    if unknown:
        raise _usage(f"no mode {', '.join(unknown)} in the model (modes: "
                     f"{', '.join(sorted(known))})", codes.UNKNOWN_MODE)
    apps = [a for a in system.applications
            if all(a.mode(m) is not None for m in modes)]
    if not apps:
        raise _usage("no application declares all of " + ", ".join(modes),
                     codes.UNKNOWN_MODE)
    for a in apps:
        declared = {(t.src, t.dst) for t in a.transitions}
        for src, dst in pairwise(modes):
            if (src, dst) not in declared:
                raise _usage(f"application '{a.name}' declares no transition "
                             f"'mode {src} -> {dst} when ...;'")
    return apps


def run_sequence(args: argparse.Namespace, system: System, modes: list[str],
                 at: list[int]) -> int:
    horizon = positive_time("simulate", "--horizon", args.horizon)
    apps = _apps(system, modes)
    label = " -> ".join(modes)
    results: list[tuple[str, list[SequenceRun], list[ChangeRun]]] = []
    for app in apps:
        runs, changes = simulate_sequence(system, app, modes, at, horizon)
        results.append((app.name, runs, changes))
    files: dict[Path, str | bytes] = {}
    if args.trace or args.gantt:
        from metah_py.generate.timeline import chrome_trace, gantt_svg

        adapted = [_adapt(r, changes, label) for _, runs, changes in results for r in runs]
        if args.trace:
            files[args.trace] = json.dumps(chrome_trace(adapted), indent=1) + "\n"
        if args.gantt:
            files[args.gantt] = gantt_svg(adapted, f"metah simulate {Path(args.file).name}"
                                          f", modes {label}")
    if files and write_files("metah simulate", files) != EXIT_OK:
        return EXIT_ERRORS
    if args.format == "json":
        sys.stdout.write(json.dumps(to_json(args.file, modes, results), indent=2) + "\n")
    else:
        sys.stdout.write(render_text(modes, results))
    bad = [(a, r) for a, runs, _ in results for r in runs if not r.ok]
    for a, r in bad:
        sys.stderr.write(f"metah simulate: CROSS-CHECK FAILED on {a}, modes {label}, "
                         f"processor {r.processor}: the simulation contradicts the "
                         "transient analysis (a bug in metah-py; please report it)\n")
        for prob in r.problems:
            sys.stderr.write(f"metah simulate:   {prob}\n")
    if bad:
        from metah_py.commands.simulate import EXIT_MISMATCH

        return EXIT_MISMATCH
    from metah_py.commands.simulate import EXIT_MISSES

    misses = any(r.result.misses for _, runs, _ in results for r in runs)
    return EXIT_MISSES if misses else EXIT_OK


def _marks(changes: list[ChangeRun], cpu: str) -> tuple[tuple[int, str], ...]:
    out: list[tuple[int, str]] = []
    for c in changes:
        off = dict(c.offsets_ns).get(cpu, 0)
        if c.effective_ns != c.requested_ns:
            out.append((c.requested_ns, f"request {c.src}->{c.dst} (deferred)"))
        out.append((c.effective_ns, f"request {c.src}->{c.dst}"))
        if off:
            out.append((c.effective_ns + off, f"{c.dst}: new released"))
        done = dict(c.complete_ns).get(cpu)
        if done is not None and done != c.effective_ns + off:
            out.append((done, f"{c.dst} complete"))
    return tuple(sorted(out))


def _adapt(r: SequenceRun, changes: list[ChangeRun], label: str) -> ProcessorRun:
    return ProcessorRun(r.app, label, r.processor, r.taskset.policy, r.taskset, r.result,
                        r.analysis, False, marks=_marks(changes, r.processor))


def _request_rows(c: ChangeRun) -> list[dict[str, Any]]:
    rows = []
    status = dict(c.status)
    analysed = dict(c.analysed_latency_ns)
    for cpu, done in c.complete_ns:
        rows.append({"name": cpu, "verdict": status.get(cpu, ChangeStatus.NOT_ANALYSED).value,
                     "offset_ns": dict(c.offsets_ns).get(cpu, 0), "complete_ns": done,
                     "observed_latency_ns": None if done is None else done - c.effective_ns,
                     "analysed_latency_ns": analysed.get(cpu)})
    return rows


def to_json(path: str, modes: list[str],
            results: list[tuple[str, list[SequenceRun], list[ChangeRun]]]) -> dict[str, Any]:
    label = " -> ".join(modes)
    all_runs = [r for _, runs, _ in results for r in runs]
    return {
        "schema": "metah-simulate/1",
        "model": path,
        "mode_sequence": modes,
        "applications": [{
            "name": app,
            "mode": label,
            "requests": [{"from": c.src, "to": c.dst, "when": c.when,
                          "requested_ns": c.requested_ns, "effective_ns": c.effective_ns,
                          "processors": _request_rows(c)} for c in changes],
            "processors": [{
                "name": r.processor,
                "policy": r.taskset.policy.value,
                "jobs_simulated": r.result.jobs_simulated,
                "horizon_ns": r.result.horizon_ns,
                "processes": [{"name": v.task, "process": v.process, "modes": list(v.modes),
                               "jobs": v.jobs, "max_response_ns": v.observed_ns,
                               "analysed_transient_response_ns": v.analysed_ns,
                               "deadline_ns": v.deadline_ns, "misses": v.misses}
                              for v in r.rows],
                "cross_check": {"ok": r.ok, "problems": list(r.problems),
                                "not_compared": list(r.not_compared)},
            } for r in runs],
        } for app, runs, changes in results],
        "misses": sum(r.result.misses for r in all_runs),
        "cross_check_ok": all(r.ok for r in all_runs),
        "options": {"exec": "worst", "releases": "periodic", "seed": 0},
    }


def render_text(modes: list[str],
                results: list[tuple[str, list[SequenceRun], list[ChangeRun]]]) -> str:
    lines: list[str] = []
    for app, runs, changes in results:
        lines.append(f"{app}, modes {' -> '.join(modes)} (asynchronous protocol with "
                     f"periodicity, offsets from the transient analysis)")
        for c in changes:
            deferred = ("" if c.effective_ns == c.requested_ns else
                        f", deferred to {format_time(c.effective_ns)} (previous change "
                        f"in progress)")
            lines.append(f"  request {c.src} -> {c.dst} (when {c.when}) at "
                         f"{format_time(c.requested_ns)}{deferred}")
            for row in _request_rows(c):
                lines.append(
                    f"    {row['name']}: new processes from +{format_time(row['offset_ns'])}"
                    f", complete after {format_time_or(row['observed_latency_ns'])} "
                    f"(analysed latency {format_time_or(row['analysed_latency_ns'])}, "
                    f"{row['verdict'].replace('_', ' ')})")
        for r in runs:
            lines.append(f"  processor {r.processor} ({policy_name(r.taskset.policy)}): "
                         f"{r.result.jobs_simulated} jobs, horizon "
                         f"{format_time(r.result.horizon_ns)}")
            rows = [["process", "modes", "jobs", "worst response", "analysed", "deadline",
                     "misses"]]
            for v in r.rows:
                rows.append([v.task, ",".join(dict.fromkeys(v.modes)), str(v.jobs),
                             format_time_or(v.observed_ns, "-"),
                             format_time_or(v.analysed_ns, "not compared"),
                             format_time(v.deadline_ns),
                             str(v.misses) if not v.misses else f"{v.misses} MISS"])
            lines.extend(text_table(rows, "    "))
            if r.ok:
                extra = (f" (not compared: {', '.join(r.not_compared)}: transient not "
                         f"analysed or not feasible)" if r.not_compared else "")
                lines.append(f"  Cross-check: observed <= analysed transient bounds and "
                             f"latencies: OK{extra}")
            else:
                lines.append("  Cross-check: FAILED -- " + "; ".join(r.problems))
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def add_arguments(p: Any) -> None:
    p.add_argument("--modes", dest="mode_sequence", metavar="A,B,...",
                   help="simulate across modes: start in A, request a change to each "
                   "next mode at the --at instants (each a declared transition)")
    p.add_argument("--at", metavar="T1,T2,...",
                   help="request instants for --modes, e.g. '25 ms,80 ms'")
    p.add_argument("--mode-events", metavar="F.json",
                   help='the sequence as JSON: {"initial": "a", "events": [{"at": '
                   '"25 ms", "mode": "b"}, ...]}')


def check_exclusive(args: argparse.Namespace) -> int | None:
    """``--modes`` runs one sequence: ``--mode``, ``--exec``/``--releases`` other than
    the defaults and the summary views do not combine with it."""
    if args.modes:
        sys.stderr.write(f"metah simulate: error: --modes and --mode do not combine "
                         f"[{codes.USAGE}]\n")
        return EXIT_USAGE
    if args.execution != "worst" or args.releases != "periodic":
        sys.stderr.write(f"metah simulate: error: --modes simulates worst-case periodic "
                         f"runs only (--exec/--releases are for one mode) [{codes.USAGE}]\n")
        return EXIT_USAGE
    return None
