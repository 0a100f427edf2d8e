"""``metah watch FILE.mh``: re-check and re-analyse a model every time it (or a file it
imports) is saved, until Ctrl-C.

Each run prints a header line with the time, then the diagnostics, or the analysis in
the summary view of ``metah analyze`` (``--verbose`` for all of it). Incremental where
cheap: a save that changes nothing but comments, blank lines or spacing is reported as
such and not re-analysed; files are watched by modification time and size, polled every
``--interval`` (no platform-specific notification service needed).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import sys
import time
from datetime import datetime
from itertools import pairwise
from pathlib import Path
from typing import Any

from metah_py.lsp.symbols import blank_comments, tokens

_SPACE = re.compile(r"\s+")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("watch", help="re-check and re-analyse a model on every save",
                       description="Re-check and re-analyse MODEL (and what it imports) "
                       "every time one of its files is saved; Ctrl-C stops.")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--interval", type=float, default=0.5, metavar="SECONDS",
                   help="how often to look for changes (default 0.5 s)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--check-only", action="store_true", help="check; do not analyse")
    g.add_argument("--verbose", action="store_true", help="the full analysis every time")
    p.set_defaults(run=run)


def files_of(path: Path) -> list[Path]:
    """The model and every file it imports, transitively (those that exist)."""
    out: list[Path] = []
    todo = [path.resolve()]
    while todo:
        p = todo.pop()
        if p in out:
            continue
        out.append(p)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        toks = tokens(text)
        for a, b in pairwise(toks):
            if a.text == "import" and b.kind == "str":
                todo.append((p.parent / b.text.strip('"')).resolve())
    return out


def stamp(files: list[Path]) -> tuple[tuple[str, int, int], ...]:
    out = []
    for f in files:
        try:
            st = os.stat(f)
            out.append((str(f), st.st_mtime_ns, st.st_size))
        except OSError:
            out.append((str(f), -1, -1))
    return tuple(out)


def meaning(files: list[Path]) -> str:
    """A digest of what the files say, comments and spacing aside: two saves with the
    same digest give the same diagnostics and the same analysis."""
    h = hashlib.sha256()
    for f in files:
        try:
            text = f.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            text = f"\0unreadable {f}"
        h.update(str(f).encode() + b"\0")
        h.update(_SPACE.sub(" ", blank_comments(text)).strip().encode("utf-8", "replace"))
    return h.hexdigest()


def once(args: argparse.Namespace) -> int:
    """One check (and analysis): what ``metah check`` and ``metah analyze`` print."""
    from metah_py.commands.common import load_checked, print_diagnostics

    loaded = load_checked(args.file)
    print_diagnostics(loaded.diagnostics)
    if not loaded.ok or loaded.system is None:
        n = sum(1 for d in loaded.diagnostics if d.severity.value == "error")
        sys.stdout.write(f"{n} error{'s' if n != 1 else ''}: not analysed\n")
        return 1
    if args.check_only or not loaded.system.applications:
        sys.stdout.write("Success: no errors\n")
        return 0
    from metah_py.analysis.system import AnalysisConfig, analyse_system
    from metah_py.commands.summary import render
    from metah_py.synth.determine import free_items, worst_case

    system = loaded.system
    if any(free_items(system, a) for a in system.applications):
        worst, _ = worst_case(system)
        if worst is None:
            sys.stdout.write("the model has free choices: run 'metah synthesize'\n")
            return 1
        system = worst
    report = analyse_system(system, AnalysisConfig(sensitivity=False))
    sys.stdout.write(render(report, "verbose" if args.verbose else "summary"))
    return 0 if report.verdict.ok else 3


def run(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if not path.is_file():
        sys.stderr.write(f"metah watch: error: no file {path}\n")
        return 2
    tty = sys.stdout.isatty()
    last_stamp: tuple[tuple[str, int, int], ...] | None = None
    last_meaning = ""
    try:
        while True:
            files = files_of(path)
            now = stamp(files)
            if now != last_stamp:
                last_stamp = now
                m = meaning(files)
                when = datetime.now().strftime("%H:%M:%S")
                if m == last_meaning:
                    sys.stdout.write(f"[{when}] {path}: saved; only comments or spacing "
                                     "changed: same result\n")
                else:
                    last_meaning = m
                    if tty:
                        sys.stdout.write("\x1b[2J\x1b[H")
                    sys.stdout.write(f"[{when}] {path} ({len(files)} file"
                                     f"{'s' if len(files) != 1 else ''})\n")
                    sys.stdout.flush()
                    try:
                        once(args)
                    except Exception as exc:  # keep watching: the next save may fix it
                        sys.stdout.write(f"metah watch: internal error: "
                                         f"{type(exc).__name__}: {exc} (a bug in metah-py; "
                                         f"'metah --traceback analyze {path}' shows where)\n")
                    sys.stdout.write(f"-- watching {path}; Ctrl-C to stop\n")
                sys.stdout.flush()
            time.sleep(args.interval)
    except KeyboardInterrupt:
        sys.stdout.write("\n")
        return 0
