"""``metah gen runtime MODEL -o DIR [--app A] [--stubs]``: write the generated Python
runtime package of one application (``DIR/<app>/``: ``wiring.py`` with the processes,
ports, connections, analysed buffers and priorities, modes and analysed responses;
``__init__.py``; ``__main__.py`` so that ``python -m <app> --duration 5s`` runs it).

``--stubs`` also writes ``DIR/nodes.py``, a skeleton with one typed function per node,
only if it does not exist: it is the user's code and is never overwritten.

Exit status: 0 written, 1 model errors or output not writable, 2 usage errors.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_OK,
    load_model,
    refuse_event_triggered,
    usage_error,
    write_files,
)


def add_target(targets: Any) -> None:
    r = targets.add_parser(
        "runtime", help="the Python runtime package of an application (metah run runs it)",
        description="Write the generated runtime package of one application.")
    r.add_argument("file", metavar="MODEL", help="a .mh model")
    r.add_argument("--app", metavar="APP", help="application (default: the first)")
    r.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="output folder (the package goes to DIR/<app>/)")
    r.add_argument("--stubs", action="store_true",
                   help="also write DIR/nodes.py, a skeleton of the node functions, "
                   "unless it exists (never overwritten)")
    r.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from metah_py.generate.runtime import node_stubs, package_name, runtime_package
    from metah_py.runtime.build import build_application

    system = load_model(args.file, "generate a runtime for")
    if isinstance(system, int):
        return system
    refused = refuse_event_triggered(system, "generate a runtime for")
    if refused is not None:
        return refused
    try:
        spec = build_application(system, args.app)
    except KeyError as exc:
        return usage_error("gen runtime", f"{exc.args[0]} [{codes.USAGE}]")
    files: dict[Path, str | bytes] = {
        args.output / name: text
        for name, text in runtime_package(spec, package_name(spec)).items()}
    stubs = args.output / "nodes.py"
    kept = False
    if args.stubs:
        if stubs.exists():
            kept = True
        else:
            files[stubs] = node_stubs(spec)
    if write_files("metah gen runtime", files, list_paths=True) != EXIT_OK:
        return EXIT_ERRORS
    if kept:
        sys.stderr.write(f"metah gen runtime: {stubs} exists and is yours: not overwritten "
                         f"[{codes.STUBS_EXIST}]\n")
    return EXIT_OK
