"""``mlab2mh translate``: one checked ``.mh`` model (and ``.map.json``) per robot, and for a
multi-robot mission ``<mission>_team.mh`` (one processor per robot, inter-robot messages
over a wireless-like bus; :mod:`metah_py.translate.team`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TextIO

from metah_py.commands.mlab2mh_common import (
    EXIT_MODEL,
    EXIT_OK,
    exec_arg,
    report,
    streams,
    time_arg,
    usage,
    write_all,
)
from metah_py.diagnostics import Diagnostics
from metah_py.translate import cnl
from metah_py.translate.cnl import ProcedureIndex
from metah_py.translate.emit import Options, Translation
from metah_py.translate.pipeline import (
    load_deduced_hardware,
    load_networks,
    place_alternatives,
    place_hardware,
    render,
    report_coverage,
    team_files,
    translate_all,
    unique_stems,
    with_deduced,
)
from metah_py.translate.profile import load_profile


def _robots_on_arg(text: str) -> dict[str, str]:
    from metah_py.translate.team import parse_robots_on

    try:
        return parse_robots_on(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("translate", help="one .mh model (and .map.json) per robot")
    p.add_argument("input", type=Path, help="mission .cdl, robot .cnl or network .json")
    p.add_argument("--library", type=Path, help="library folder (CDL library, CNL procedures)")
    p.add_argument("--profile", type=Path, required=True, help="timing profile (TOML)")
    p.add_argument("-o", "--output", type=Path, required=True, help="output folder")
    tv = p.add_mutually_exclusive_group()
    tv.add_argument("-q", "--quiet", dest="view", action="store_const", const="quiet",
                    help="errors only (warnings counted), then the files written")
    tv.add_argument("--summary", dest="view", action="store_const", const="summary",
                    help="errors, warnings counted by code, one line per robot")
    p.add_argument("--default-period", type=time_arg, metavar="TIME",
                   help="period of nodes with no inputs and no profile period, e.g. '1 s'")
    p.add_argument("--default-exec-time", type=exec_arg, metavar="TIME",
                   help="execution time of procedures the profile does not list")
    p.add_argument("--hardware", type=Path, metavar="ROBOT.toml",
                   help="robot quantities and constraints that deduce critical periods")
    p.add_argument("--alternatives", type=Path, metavar="FILE.toml",
                   help="behaviours and their cheaper substitutes (choice points)")
    p.add_argument("--robots-on", type=_robots_on_arg, metavar="ROBOT=PROCESSOR[,...]",
                   action="append", default=[],
                   help="multi-robot missions: run these robots on these processors of the "
                   "team model (default: one processor per robot)")
    p.set_defaults(run=run)


def _mode_detail(tr: Translation) -> str:
    """`` (6 combinations of 2 FSAs, 10 transitions)`` after the mode count of a summary
    line (docs/mlab2mh.md, Modes)."""
    n = sum(len(a.transitions) for a in tr.system.applications)  # as written in the .mh
    moves = f"{n} transition{'s' if n != 1 else ''}"
    if tr.mode_scheme == "product":
        k = len({f for parts in tr.mode_states.values() for f, _, _ in parts})
        if k > 1:
            c = len(tr.mode_states)
            return (f" ({c} combination{'s' if c != 1 else ''} of {k} FSAs, {moves})")
        return f" ({moves})"
    if tr.mode_scheme == "per-fsa":
        return f" (one per FSA state, over-estimated: ML410; {moves})"
    return ""


def run(args: argparse.Namespace) -> int:
    out, err = streams()
    return translate(args, out, err)


def translate(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    diags = Diagnostics()
    if args.library is not None and not args.library.is_dir():
        return usage(err, f"--library {args.library}: not a folder")
    if args.library is not None and args.input.suffix.lower() == ".cdl":
        from metah_py.translate.cdl.library import check_library

        if not check_library(args.library, diags):  # before reading anything under it
            report(diags, err)
            return EXIT_MODEL
    profile = load_profile(args.profile, diags)
    hardware = load_deduced_hardware(args.hardware, diags) if args.hardware else None
    if hardware is not None and profile is not None:
        profile = with_deduced(profile, hardware, diags)
    alternatives = None
    if args.alternatives:
        from metah_py.translate.alternatives import load_alternatives

        alternatives = load_alternatives(args.alternatives, diags)
    index = cnl.library_index(args.library, diags) if args.library else ProcedureIndex()
    nets = load_networks(args.input, args.library, diags)
    if profile is None or not nets or diags.has_errors:
        report(diags, err)
        return EXIT_MODEL
    opts = Options(args.default_period, args.default_exec_time)
    trs = translate_all(nets, profile, index, opts, diags)
    if hardware is not None:
        trs = [place_hardware(tr, hardware, diags) for tr in trs]
    if alternatives:
        trs = [place_alternatives(tr, alternatives) for tr in trs]
    files: dict[str, str] = {}
    for tr, stem in zip(trs, unique_stems([t.network for t in trs]), strict=True):
        text = render(tr, diags)
        if text is None:
            continue
        files[f"{stem}.mh"] = text
        files[f"{stem}.map.json"] = json.dumps(tr.name_map(), indent=2, sort_keys=False) + "\n"
    team = (team_files(args.input, trs, args.robots_on,
                       bool(args.hardware or args.alternatives), diags)
            if not diags.has_errors else {})
    files.update(team)
    if diags.has_errors or not files:
        report(diags, err)
        return EXIT_MODEL
    cov = report_coverage([t.network for t in trs], diags)
    if not write_all(args.output, files, diags):
        report(diags, err)
        return EXIT_MODEL
    view = getattr(args, "view", None)
    report(diags, err, view)
    if view != "quiet":
        print(f"mlab2mh: {cov.line()}", file=err)
    if view == "summary":
        for tr, stem in zip(trs, unique_stems([t.network for t in trs]), strict=True):
            if f"{stem}.mh" not in files:
                continue
            modes = sum(len(a.modes) for a in tr.system.applications)
            print(f"{args.output / (stem + '.mh')}: robot {tr.app_name}: {modes} mode"
                  f"{'s' if modes != 1 else ''}{_mode_detail(tr)}, "
                  f"{len(tr.system.processes)} process"
                  f"{'es' if len(tr.system.processes) != 1 else ''}", file=out)
        for name in team:
            if name.endswith(".mh"):
                print(f"{args.output / name}: team of {len(trs)} robots", file=out)
        return EXIT_OK
    for name in files:
        if name.endswith(".mh"):
            print(str(args.output / name), file=out)
    return EXIT_OK
