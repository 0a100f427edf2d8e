"""What the ``mlab2mh`` commands share: reporting diagnostics (with ``--quiet`` and
``--summary``), usage errors, all-or-nothing output, and reading the input networks."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TextIO

from metah_py import codes, exit_status
from metah_py.diagnostics import Diagnostics, Span
from metah_py.model import ExecTime
from metah_py.output import OutputError, write_outputs
from metah_py.translate.network import Network
from metah_py.translate.pipeline import load_networks
from metah_py.translate.profile import TimeSyntaxError, parse_exec, parse_time

EXIT_OK, EXIT_MODEL, EXIT_USAGE = exit_status.OK, exit_status.ERRORS, exit_status.USAGE


def streams() -> tuple[TextIO, TextIO]:
    """Standard output and error, looked up at call time (tests capture them)."""
    return sys.stdout, sys.stderr


def time_arg(text: str) -> int:
    """A positive time option (``'1 s'``), exact ns."""
    try:
        value = parse_time(text)
    except TimeSyntaxError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    if value <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be positive")
    return value


def exec_arg(text: str) -> ExecTime:
    """An execution time option (``'2 ms'`` or ``'1 ms .. 2 ms'``)."""
    try:
        return parse_exec(text)
    except TimeSyntaxError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def report(diags: Diagnostics, err: TextIO, view: str | None = None) -> None:
    """Every diagnostic; with ``--quiet`` or ``--summary`` the errors, and the warnings
    counted (by code for ``--summary``)."""
    if view is None:
        for d in diags:
            print(d.render(), file=err)
        return
    for d in diags.errors:
        print(d.render(), file=err)
    warnings = diags.warnings
    if not warnings:
        return
    by_code: dict[str, int] = {}
    for d in warnings:
        by_code[d.code] = by_code.get(d.code, 0) + 1
    detail = ("" if view == "quiet" else " (" + ", ".join(
        f"{c} x{n}" for c, n in sorted(by_code.items())) + ")")
    print(f"mlab2mh: {len(warnings)} warning{'s' if len(warnings) != 1 else ''}{detail}; "
          "run without --quiet/--summary to see them", file=err)


def usage(err: TextIO, message: str) -> int:
    print(f"mlab2mh: error: {message} [{codes.USAGE.code}]", file=err)
    return EXIT_USAGE


def write_all(out_dir: Path, files: dict[str, str], diags: Diagnostics) -> bool:
    """Write ``files`` (name -> text) into ``out_dir``, all or nothing."""
    try:
        write_outputs({out_dir / name: text for name, text in files.items()})
    except OutputError as exc:
        diags.error(Span(str(out_dir), 1, 1), codes.TRANSLATE_OUTPUT, str(exc))
        return False
    return True


def input_networks(args: argparse.Namespace, diags: Diagnostics,
                    err: TextIO) -> list[Network] | int:
    """The networks of ``args.input`` (with ``args.library``), or the exit status after
    reporting why there are none."""
    if args.library is not None and not args.library.is_dir():
        return usage(err, f"--library {args.library}: not a folder")
    nets = load_networks(args.input, args.library, diags)
    if not nets or diags.has_errors:
        report(diags, err)
        return EXIT_MODEL
    return nets


def fail(diags: Diagnostics, err: TextIO) -> int:
    report(diags, err)
    return EXIT_MODEL
