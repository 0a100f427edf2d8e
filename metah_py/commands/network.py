"""``mlab2mh network``: the expanded per-robot networks, as JSON or CNL."""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
from typing import TextIO

from metah_py import codes
from metah_py.commands.mlab2mh_common import (
    EXIT_OK,
    EXIT_USAGE,
    fail,
    input_networks,
    report,
    streams,
    write_all,
)
from metah_py.diagnostics import Diagnostics
from metah_py.output import robot_stem
from metah_py.translate.pipeline import unique_stems


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("network", help="print the expanded per-robot networks")
    p.add_argument("input", type=Path, help="mission .cdl, robot .cnl or network .json")
    p.add_argument("--library", type=Path, help="library folder")
    p.add_argument("--format", choices=("json", "cnl"), default="json")
    p.add_argument("-o", "--output", type=Path, help="folder: one file per robot")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out, err = streams()
    return network(args, out, err)


def network(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    diags = Diagnostics()
    nets = input_networks(args, diags, err)
    if isinstance(nets, int):
        return nets
    report(diags, err)
    if args.format == "json":
        doc = json.dumps({"schema": "mlab2mh-network/1",
                          "networks": [n.to_json() for n in nets]}, indent=2) + "\n"
        if args.output is None:
            out.write(doc)
            return EXIT_OK
        name = robot_stem(args.input.stem) + ".json"
        return EXIT_OK if write_all(args.output, {name: doc}, diags) else fail(diags, err)
    try:
        write_cnl = importlib.import_module("metah_py.translate.cnl_writer").write_cnl
    except (ImportError, AttributeError):
        print("mlab2mh: error: CNL output is not available in this build (no cnl_writer) "
              f"[{codes.USAGE.code}]", file=err)
        return EXIT_USAGE
    texts = {f"{stem}.cnl": str(write_cnl(n)) for n, stem in zip(nets, unique_stems(nets),
                                                              strict=True)}
    if args.output is None:
        out.write("".join(texts.values()))
        return EXIT_OK
    return EXIT_OK if write_all(args.output, texts, diags) else fail(diags, err)
