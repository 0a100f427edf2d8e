"""``metah synthesize MODEL``: choose the free periods, priorities, parameters and
alternatives so that the exact analysis proves the model on time (``docs/synthesis.md``).

Exit status: 0 a verified assignment (``optimal`` or ``feasible``), 3 ``infeasible`` (with
the conflict and the smallest relaxation), 6 ``unknown`` (the search gave up: timeout),
1 model errors or an output that cannot be written, 2 usage errors (bad objective,
weight or timeout), 70 internal error (including the encoding and the analysis
disagreeing: a bug, reported loudly).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

from metah_py import codes, exit_status
from metah_py.commands.common import UsageError, distinct_outputs, load_model, positive_time
from metah_py.lang.printer import format_system
from metah_py.output import OutputError, write_outputs
from metah_py.progress import enabled as progress_enabled
from metah_py.synth.problem import SynthesisError
from metah_py.synth.search import Progress
from metah_py.synth.synthesize import Result, synthesize
from metah_py.synth.text import result_json, result_text, why_not

DEFAULT_TIMEOUT = "60 s"


def add_parser(sub: Any) -> None:
    p = sub.add_parser("synthesize", help="choose free periods, priorities, parameters and "
                                          "alternatives (exact, re-proved)")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--app", metavar="APP", help="the application (default: the only one)")
    p.add_argument("--objective", metavar="O",
                   help="max-rate | min-utilization | max-slack | max-quality | max:PARAM | "
                        "min:PARAM, several separated by commas (lexicographic); default "
                        "max-quality,max-rate with choices, else max-rate")
    p.add_argument("--weight", action="append", default=[], metavar="PROCESS=W",
                   help="weight of a period in max-rate (default 1; repeatable)")
    p.add_argument("-o", "--output", metavar="OUT.mh",
                   help="write the fully determined model")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--timeout", metavar="TIME", default=DEFAULT_TIMEOUT,
                   help=f"wall-clock limit: give up after this long (default "
                        f"{DEFAULT_TIMEOUT}; 'none' for no limit)")
    p.add_argument("--work", metavar="N", type=_work, default=None,
                   help="counted work limit (Z3 resource units and analysis judgements): "
                        "a reproducible limit, the same on any machine and load "
                        "(default none)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=run)


def _work(text: str) -> int:
    try:
        n = int(text.replace("_", ""))
    except ValueError:
        n = 0
    if n <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' is not a positive whole number")
    return n


def _timeout(text: str) -> float | None:
    """Seconds, or ``None`` for ``--timeout none``."""
    if text.strip().lower() == "none":
        return None
    ns = positive_time("synthesize", "--timeout", text)
    assert ns is not None
    return ns / 1e9


def _weights(items: list[str]) -> dict[str, Fraction]:
    out: dict[str, Fraction] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            w = Fraction(value.strip())
        except (ValueError, ZeroDivisionError):
            w = Fraction(-1)
        if not sep or not name.strip() or w <= 0:
            raise UsageError("synthesize", f"--weight {item}: write PROCESS=W with a positive "
                                           f"number W [{codes.USAGE}]")
        out[name.strip()] = w
    return out


class _Ticker:
    """Progress on stderr for searches longer than about a second and a half: on a
    terminal (redrawn in place), or wherever ``METAH_PROGRESS=always`` says (one line
    per update); never in a pipe, a file or a CI log otherwise (``metah_py.progress``)."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet or not progress_enabled(sys.stderr)
        self.start = time.monotonic()
        self.shown = False
        self.tty = sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, p: Progress) -> None:
        # the command's own clock: the heuristic, the search and each probe of an
        # explanation report their own elapsed time
        elapsed = time.monotonic() - self.start
        if self.quiet or elapsed < 1.5 or elapsed - self.last < 1.0:
            return
        self.last = elapsed
        line = (f"synthesize: {p.stage}: {p.iterations} proposals, {p.cuts} cuts learnt, "
                f"{elapsed:.1f} s")
        if self.tty:
            sys.stderr.write("\r" + line + "\x1b[K")
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()
        self.shown = True

    def done(self) -> None:
        if self.shown and self.tty:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    timeout_s = _timeout(args.timeout)
    weights = _weights(args.weight)
    # writing the determined model over its source would lose the free choices
    distinct_outputs("synthesize", {"-o": Path(args.output) if args.output else None},
                     (args.file,))
    system = load_model(args.file, "synthesize", allow_free=True)
    if isinstance(system, int):
        return system
    ticker = _Ticker(args.quiet)
    try:
        result = synthesize(system, args.app, objectives=args.objective,
                            timeout_s=timeout_s, weights=weights, progress=ticker,
                            work=args.work)
    except SynthesisError as exc:
        ticker.done()
        raise UsageError("synthesize", f"{exc} [{codes.USAGE}]") from None
    reasons = why_not(result, timeout_s, args.work, ticker) if result.system is not None \
        else []
    ticker.done()
    written = None
    if args.output and result.system is not None:
        text = _header(args, result) + format_system(result.system)
        try:
            write_outputs({Path(args.output): text})
        except OutputError as exc:
            sys.stderr.write(f"metah synthesize: error: {exc} [{codes.IO_ERROR}]\n")
            return exit_status.ERRORS
        written = args.output
    if args.format == "json":
        doc = result_json(result, args.file, reasons, written)
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        sys.stdout.write(result_text(result, reasons, written))
    return {"optimal": exit_status.OK, "feasible": exit_status.OK,
            "infeasible": exit_status.VERDICT_FALSE}.get(result.status, exit_status.GAVE_UP)


def _header(args: argparse.Namespace, r: Result) -> str:
    objs = ", then ".join(o.objective.text for o in r.objectives)
    return (f"-- Synthesized by 'metah synthesize' from {args.file} (application "
            f"{r.application}): {r.status} for {objs}.\n"
            f"-- Every free choice is fixed; 'metah analyze' re-proves it.\n")
