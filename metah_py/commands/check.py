"""``metah check FILE...``: parse and validate models, report every problem."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from metah_py.commands.common import load_checked


def add_parser(sub: Any) -> None:
    p = sub.add_parser("check", help="parse and validate .mh models")
    p.add_argument("files", nargs="+", metavar="FILE", help="models to check")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    results = [load_checked(f) for f in args.files]
    n_err = sum(1 for r in results for d in r.diagnostics if d.severity.value == "error")
    n_warn = sum(1 for r in results for d in r.diagnostics if d.severity.value == "warning")
    if args.format == "json":
        import json

        doc = {
            "schema": "metah-check/1",
            "files": [
                {
                    "path": r.path,
                    "ok": r.ok,
                    "diagnostics": [d.to_json() for d in r.diagnostics],
                }
                for r in results
            ],
            "errors": n_err,
            "warnings": n_warn,
        }
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        for r in results:
            for d in r.diagnostics:
                sys.stdout.write(d.render() + "\n")
        n = len(results)
        files = f"{n} file{'s' if n != 1 else ''}"
        if n_err:
            bad = sum(1 for r in results if not r.ok)
            sys.stdout.write(
                f"Found {n_err} error{'s' if n_err != 1 else ''}"
                f"{_w(n_warn)} in {bad} of {files}\n"
            )
        else:
            procs = sum(len(r.system.processes) for r in results if r.system)
            sys.stdout.write(f"Success: no errors{_w(n_warn)} in {files} ({procs} process"
                             f"{'' if procs == 1 else 'es'})\n")
    return 1 if n_err else 0


def _w(n: int) -> str:
    return f", {n} warning{'s' if n != 1 else ''}" if n else ""
