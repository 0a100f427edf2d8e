"""``metah examples [NAME...] [-o DIR]``: the example models bundled with metah-py.

::

    metah examples              # list the bundled models with their first comment line
    metah examples -o DIR       # copy every model (with lib/ and profiles/) into DIR
    metah examples figure8 -o DIR   # copy only the named models (plus lib/ and profiles/)

The models come from the installed package (``metah_py/_bundled/models`` in a wheel, the
checkout's ``models/`` otherwise: :func:`metah_py.resources.models_dir`), so a user who
only ran ``pip install metah-py`` can follow the tutorial. Copying writes every file or
none; files already in ``DIR`` are replaced.

Exit status: 0 ok; 1 the output cannot be written; 2 an unknown example name.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from metah_py.commands.common import EXIT_OK, usage_error, write_files
from metah_py.resources import models_dir

__all__ = ["add_parser", "bundled_examples", "run"]


def add_parser(sub: Any) -> None:
    p = sub.add_parser("examples", help="list or copy the bundled example models")
    p.add_argument("names", nargs="*", metavar="NAME",
                   help="examples to copy (default: all), with or without '.mh'")
    p.add_argument("-o", "--output", type=Path, metavar="DIR",
                   help="copy the examples (and the lib/ and profiles/ they use) into DIR")
    p.set_defaults(run=run)


def bundled_examples() -> dict[str, Path]:
    """The example models (name without ``.mh`` -> path), sorted by name."""
    return {p.stem: p for p in sorted(models_dir().glob("*.mh"))}


def _summary(path: Path) -> str:
    for line in path.read_text(encoding="utf-8").splitlines():
        text = line.strip()
        if text.startswith("--"):
            return text.lstrip("-").strip()
        if text:
            break
    return ""


def _support_files() -> list[Path]:
    """Files every example may import or read (``lib/``, ``profiles/``)."""
    root = models_dir()
    return sorted(p for p in root.rglob("*") if p.is_file() and p.parent != root)


def run(args: argparse.Namespace) -> int:
    examples = bundled_examples()
    wanted = [n[:-3] if n.endswith(".mh") else n for n in args.names]
    unknown = [n for n in wanted if n not in examples]
    if unknown:
        return usage_error("examples", f"no example {', '.join(unknown)} (examples: "
                                       f"{', '.join(examples)})")
    chosen = {n: examples[n] for n in (wanted or examples)}
    if args.output is None:
        width = max((len(n) for n in chosen), default=0)
        for name, path in chosen.items():
            sys.stdout.write(f"{name.ljust(width)}  {_summary(path)}\n")
        return EXIT_OK
    root = models_dir()
    files: dict[Path, str | bytes] = {
        args.output / p.relative_to(root): p.read_bytes()
        for p in [*chosen.values(), *_support_files()]}
    return write_files("metah examples", files, list_paths=True)
