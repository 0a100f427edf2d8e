"""``mlab2mh profile-skeleton``: every procedure and critical node a mission needs, as a
timing profile with placeholders."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from metah_py.commands.mlab2mh_common import EXIT_MODEL, EXIT_OK, input_networks, report, streams
from metah_py.diagnostics import Diagnostics


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("profile-skeleton",
                       help="a complete timing profile (placeholders) for a mission")
    p.add_argument("input", type=Path, help="mission .cdl, robot .cnl or network .json")
    p.add_argument("--library", type=Path, help="library folder (CDL library, CNL procedures)")
    p.add_argument("-o", "--output", type=Path, metavar="PROFILE.toml",
                   help="write the profile here (default: standard output)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out, err = streams()
    return skeleton(args, out, err)


def skeleton(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from metah_py.output import OutputError, write_outputs
    from metah_py.translate.skeleton import render_skeleton

    diags = Diagnostics()
    nets = input_networks(args, diags, err)
    if isinstance(nets, int):
        return nets
    text = render_skeleton(nets, str(args.input))
    report(diags, err)
    if args.output is None:
        out.write(text)
        return EXIT_OK
    try:
        write_outputs({args.output: text})
    except OutputError as exc:
        print(f"mlab2mh: error: {exc}", file=err)
        return EXIT_MODEL
    print(str(args.output), file=out)
    return EXIT_OK
