"""``metah allocate MODEL.mh [--optimal] [--objective processors|balance] -o OUT.mh``:
place the processes the application leaves unbound onto its processors, verified by the
exact analysis (``docs/distribution.md``).

Exit status: 0 allocated (OUT.mh written); 1 model errors; 2 usage; 3 proved impossible
(``--optimal`` or pinned processes alone infeasible); 6 no allocation found without a
proof (the heuristic failed, or the optimal search reached its node budget).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from metah_py import codes, exit_status
from metah_py.analysis.allocate import AllocationResult, allocate
from metah_py.commands.common import UsageError, distinct_outputs, load_checked, print_diagnostics
from metah_py.lang.printer import format_system
from metah_py.output import OutputError, write_outputs
from metah_py.validate import validate


def add_parser(sub: Any) -> None:
    p = sub.add_parser("allocate", help="place unbound processes onto processors")
    p.add_argument("file", metavar="MODEL.mh")
    p.add_argument("--optimal", action="store_true",
                   help="exact branch-and-bound search (small systems) instead of the "
                        "first-fit / worst-fit decreasing heuristic")
    p.add_argument("--objective", choices=("processors", "balance"), default="processors",
                   help="fewest processors (default) or lowest peak utilization")
    p.add_argument("--app", metavar="NAME", help="application (default: the first)")
    p.add_argument("-o", "--output", metavar="OUT.mh", help="write the allocated model")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    distinct_outputs("allocate", {"-o": Path(args.output) if args.output else None},
                     (args.file,))
    loaded = load_checked(args.file)
    # unbound processes are what this command is for: MH405 is not an error here
    diags = [d for d in loaded.diagnostics if d.code != codes.UNBOUND_PROCESS.code]
    print_diagnostics(diags)
    system = loaded.system
    if system is None or any(d.severity.value == "error" for d in diags):
        return exit_status.ERRORS
    apps = [a.name for a in system.applications]
    if not apps:
        sys.stderr.write(f"{args.file}: error: the model has no application to allocate "
                         f"[{codes.NO_APPLICATION}]\n")
        return exit_status.ERRORS
    if args.app is not None and args.app not in apps:
        raise UsageError("allocate", f"no application '{args.app}' (the model has "
                                     f"{', '.join(apps)}) [{codes.USAGE}]")
    result = allocate(system, args.app, optimal=args.optimal, objective=args.objective)
    written = None
    if result.system is not None:
        assert not [d for d in validate(result.system) if d.severity.value == "error"]
        if args.output:
            try:
                write_outputs({Path(args.output): _header(args, result)
                               + format_system(result.system)})
            except OutputError as exc:
                sys.stderr.write(f"metah allocate: error: {exc} [{codes.IO_ERROR}]\n")
                return exit_status.ERRORS
            written = args.output
    if args.format == "json":
        sys.stdout.write(json.dumps(_json(result, args.file, written), indent=2) + "\n")
    else:
        sys.stdout.write(_text(result, written))
    return {"allocated": exit_status.OK, "infeasible": exit_status.VERDICT_FALSE,
            "not_found": exit_status.GAVE_UP, "gave_up": exit_status.GAVE_UP}[result.status]


def _header(args: argparse.Namespace, r: AllocationResult) -> str:
    return (f"-- Allocated by 'metah allocate' from {Path(args.file).name} ({r.method}, "
            f"objective {r.objective}); verified by the exact analysis.\n")


def _text(r: AllocationResult, written: str | None) -> str:
    if r.status != "allocated":
        return f"No allocation: {r.reason}.\n"
    lines = [f"Allocated ({r.method}, objective {r.objective}): {r.processors_used} "
             f"processor{'s' if r.processors_used != 1 else ''} used, peak utilization "
             f"{float(r.peak_utilization or 0) * 100:.1f}%; verified by the exact analysis"]
    by_cpu: dict[str, list[str]] = {}
    for p, c in r.placement:
        by_cpu.setdefault(c, []).append(p)
    lines += [f"  on {c} ({', '.join(ps)});" for c, ps in by_cpu.items()]
    if written:
        lines.append(f"Wrote {written}")
    return "\n".join(lines) + "\n"


def _json(r: AllocationResult, path: str, written: str | None) -> dict[str, Any]:
    return {
        "schema": "metah-allocate/1",
        "model": path,
        "status": r.status,
        "method": r.method,
        "objective": r.objective,
        "placement": [{"process": p, "processor": c} for p, c in r.placement],
        "processors_used": r.processors_used,
        "peak_utilization": None if r.peak_utilization is None else str(r.peak_utilization),
        "search_nodes": r.nodes,
        "reason": r.reason or None,
        "output": written,
    }
