"""``metah fmt FILE...``: print models canonically (``--check``, ``--in-place``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from metah_py.commands.common import print_diagnostics, write_files
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_with_layout
from metah_py.lang.printer import format_system


def add_parser(sub: Any) -> None:
    p = sub.add_parser("fmt", help="pretty-print .mh models canonically")
    p.add_argument("files", nargs="+", metavar="FILE")
    g = p.add_mutually_exclusive_group()
    g.add_argument("-i", "--in-place", action="store_true", help="rewrite the files")
    g.add_argument("--check", action="store_true",
                   help="exit 1 if a file is not canonically formatted; change nothing")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    diags = Diagnostics()
    out: dict[Path, str] = {}
    for f in args.files:
        loaded = load_with_layout(f, diags)
        if loaded is not None:
            system, layout = loaded
            out[Path(f)] = format_system(system, only_path=f, layout=layout)
    if diags.has_errors:
        print_diagnostics(diags.sorted())
        sys.stderr.write("metah fmt: nothing written: fix the errors above first\n")
        return 1
    if args.check:
        changed = [p for p, text in out.items() if p.read_text(encoding="utf-8") != text]
        for p in changed:
            sys.stdout.write(f"{p}: would be reformatted\n")
        return 1 if changed else 0
    if args.in_place:
        return write_files("metah fmt", out)
    sys.stdout.write("\n".join(out.values()))
    return 0
