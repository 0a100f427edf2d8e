"""``mlab2mh coverage``: the procedures the networks use vs the behaviour library."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TextIO

from metah_py import codes
from metah_py.commands.mlab2mh_common import EXIT_MODEL, EXIT_OK, report, streams
from metah_py.diagnostics import Diagnostics, Span
from metah_py.translate.pipeline import load_networks


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("coverage", help="procedures the networks use vs the behaviour library")
    p.add_argument("inputs", type=Path, nargs="+",
                   help="missions (.cdl), networks (.cnl, .json) or folders of them")
    p.add_argument("--library", type=Path, help="library folder (for .cdl missions)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out, err = streams()
    return coverage(args, out, err)


def coverage(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """The table of procedures used by the given networks vs implemented ones."""
    from metah_py.behaviors import FSA_KEY
    from metah_py.behaviors import coverage as library_coverage

    diags = Diagnostics()
    files: list[Path] = []
    for p in args.inputs:
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.suffix.lower() in (".cdl", ".cnl",
                                                                            ".json"))
            if not found:
                diags.error(Span(str(p), 1, 1), codes.TRANSLATE_INPUT_KIND,
                            "no .cdl mission, .cnl or .json network in this folder")
            files += found
        else:
            files.append(p)
    uses: list[tuple[str, bool]] = []
    missions: dict[str, set[str]] = {}
    for f in files:
        for net in load_networks(f, args.library, diags):
            gen = {p.name for p in net.procedures}
            for n in net.nodes:
                uses.append((n.proc, n.proc in gen))
                missions.setdefault(FSA_KEY if n.proc in gen else n.proc, set()).add(str(f))
    if diags.has_errors:
        report(diags, err)
        return EXIT_MODEL
    cov = library_coverage(uses)
    rows = sorted(cov.used.items(), key=lambda kv: (-kv[1], kv[0]))
    if args.format == "json":
        doc = {"schema": "mlab2mh-coverage/1",
               "procedures": [{"procedure": p, "nodes": k, "inputs": len(missions[p]),
                               "implemented": p not in cov.missing} for p, k in rows],
               "implemented": len(cov.implemented), "used": len(cov.used),
               "nodes_implemented": cov.nodes_implemented, "nodes": cov.nodes_total,
               "missing": list(cov.missing)}
        out.write(json.dumps(doc, indent=2) + "\n")
        return EXIT_OK
    w = max([len(p) for p, _ in rows] + [9])
    print(f"{'procedure':<{w}}  {'nodes':>6}  {'inputs':>6}  implemented", file=out)
    for p, k in rows:
        print(f"{p:<{w}}  {k:>6}  {len(missions[p]):>6}  "
              f"{'yes' if p not in cov.missing else 'NO'}", file=out)
    print(cov.line(), file=out)
    return EXIT_OK
