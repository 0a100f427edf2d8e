"""``metah gen dot``: Graphviz diagrams.

::

    metah gen dot MODEL.mh -o DIR [--mode M]... [--png]
    metah gen dot --network NET.json|ROBOT.cnl|MISSION.cdl [--library DIR]
                  [--profile P.toml] [--default-period T] -o DIR [--mode M]... [--png]

A model gives one architecture view per application and mode
(``<app>.<mode>.architecture.dot``); a MissionLab network gives, per robot, the dataflow
network (``<robot>.dataflow.dot``), one dataflow view per FSA state
(``<robot>.<mode>.dataflow.dot``) and the behaviour structure (``<robot>.behaviour.dot``).
Every ``.dot`` is also rendered to ``.svg`` (and ``.png`` with ``--png``) when Graphviz's
``dot`` is installed; without it only ``.dot`` files are written, with a warning.

Exit status: 0 written, 1 model/input errors or output not writable, 2 usage errors.
Nothing is written unless every file could be produced.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_USAGE,
    check_modes,
    load_model,
    positive_time,
    write_files,
)
from metah_py.diagnostics import Diagnostics, render_text
from metah_py.generate.dot import (
    architecture_views,
    behaviour_view,
    dataflow_views,
    network_modes,
)
from metah_py.generate.dotgraph import DotError, dot_program, render_images
from metah_py.output import robot_stem
from metah_py.translate.network import Network
from metah_py.translate.profile import Profile


def add_parser(sub: Any) -> None:
    p = sub.add_parser("gen", help="generate artefacts from a model (gen dot: diagrams; "
                       "gen runtime: the Python runtime)")
    targets = p.add_subparsers(dest="target", metavar="TARGET", required=True,
                               parser_class=type(p))
    d = targets.add_parser(
        "dot", help="Graphviz diagrams: architecture per mode, MissionLab dataflow and "
        "behaviours",
        description="Write Graphviz diagrams (.dot, plus .svg/.png when 'dot' is installed).")
    d.add_argument("file", metavar="MODEL", nargs="?", help="a .mh model")
    d.add_argument("--network", metavar="NET", type=Path,
                   help="a MissionLab network (.json, .cnl) or mission (.cdl, needs "
                   "--library) instead of a model")
    d.add_argument("--library", type=Path, metavar="DIR",
                   help="MissionLab library folder (for a .cdl mission)")
    d.add_argument("--profile", type=Path, metavar="P.toml",
                   help="mlab2mh timing profile: periods of critical nodes (colours, groups)")
    d.add_argument("--default-period", metavar="TIME",
                   help="period of source nodes the profile does not list, e.g. '1 s'")
    d.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="output folder")
    d.add_argument("--mode", action="append", dest="modes", metavar="MODE",
                   help="only this mode (repeatable)")
    d.add_argument("--png", action="store_true", help="also render PNG images")
    d.set_defaults(run=run)
    from metah_py.commands.gen_runtime import add_target

    add_target(targets)


def _err(message: str) -> None:
    sys.stderr.write(f"metah gen dot: error: {message}\n")


def run(args: argparse.Namespace) -> int:
    if args.file is None and args.network is None:
        _err(f"give a MODEL or --network NET [{codes.USAGE}]")
        return EXIT_USAGE
    if args.file is not None and args.network is not None:
        _err(f"give either a MODEL or --network NET, not both [{codes.USAGE}]")
        return EXIT_USAGE
    if args.file is not None:
        extra = [opt for opt, v in (("--library", args.library), ("--profile", args.profile),
                                    ("--default-period", args.default_period)) if v is not None]
        if extra:
            verb = "apply" if len(extra) > 1 else "applies"
            _err(f"{', '.join(extra)} {verb} to --network NET only, not to a MODEL "
                 f"[{codes.USAGE}]")
            return EXIT_USAGE
    default_period = positive_time("gen dot", "--default-period", args.default_period)
    result = (_model_views(args) if args.file is not None
              else _network_views(args, default_period))
    if isinstance(result, int):
        return result
    return emit(result, args.output, args.png, "metah gen dot")


def _model_views(args: argparse.Namespace) -> dict[str, str] | int:
    system = load_model(args.file, "draw")
    if isinstance(system, int):
        return system
    bad = check_modes("gen dot", system, args.modes, args.file)
    if bad is not None:
        return bad
    report = analyse_system(system, AnalysisConfig(
        modes=None if args.modes is None else tuple(sorted(set(args.modes))),
        sensitivity=False, advice=True))
    return architecture_views(system, report, modes=args.modes)


def _network_views(args: argparse.Namespace, default_period: int | None
                   ) -> dict[str, str] | int:
    from metah_py.translate.pipeline import load_networks
    from metah_py.translate.profile import Profile, load_profile

    diags = Diagnostics()
    profile = Profile()
    if args.profile is not None:
        loaded = load_profile(args.profile, diags)
        if loaded is None:
            sys.stderr.write(render_text(diags.sorted()))
            return EXIT_ERRORS
        profile = loaded
    nets = load_networks(args.network, args.library, diags)
    if diags.has_errors or not nets:
        sys.stderr.write(render_text(diags.sorted()))
        return EXIT_ERRORS
    out: dict[str, str] = {}
    stems: dict[str, int] = {}
    known_modes: set[str] = set()
    for net in nets:
        stem = robot_stem(net.module)
        stems[stem] = stems.get(stem, 0) + 1
        if stems[stem] > 1:
            stem = f"{stem}_{stems[stem]}"
        got = network_diagrams(net, profile, default_period, diags, args.modes, stem)
        if got is None:
            sys.stderr.write(render_text(diags.sorted()))
            if args.profile is None and default_period is None:
                _err("give the periods of the source nodes with --profile P.toml or "
                     "--default-period TIME")
            return EXIT_ERRORS
        views, names = got
        known_modes |= set(names)
        out.update(views)
    if args.modes:
        unknown = [m for m in args.modes if m not in known_modes]
        if unknown:
            _err(f"no mode {', '.join(unknown)} in {args.network} (modes: "
                 f"{_listing(sorted(known_modes))}) [{codes.UNKNOWN_MODE}]")
            return EXIT_USAGE
    return out


def network_diagrams(net: Network, profile: Profile, default_period_ns: int | None,
                     diags: Diagnostics, modes: Iterable[str] | None = None,
                     stem: str | None = None) -> tuple[dict[str, str], list[str]] | None:
    """Dataflow views (and, without ``modes``, the behaviour view) of one robot network,
    with periods derived from ``profile`` and the translator's grouping and mode names;
    also returns every mode name. ``None`` with diagnostics when periods cannot be
    derived (ML401/ML402)."""
    from metah_py.model import ExecTime
    from metah_py.translate.cnl import ProcedureIndex
    from metah_py.translate.emit import Options, translate_network
    from metah_py.translate.periods import derive_periods

    # The stages (period derivation, translation) run here; the generators only draw.
    periods = derive_periods(net, profile, default_period_ns, diags)
    if periods is None:
        return None
    # Execution times do not matter for the drawing: missing ones count as zero.
    tr = translate_network(net, profile, ProcedureIndex(),
                           Options(default_period_ns, ExecTime(0)), diags)
    if tr is None:
        return None
    wanted = None if modes is None else list(modes)
    out = dataflow_views(net, periods.periods, tr, modes=wanted, stem=stem)
    if wanted is None:
        out.update(behaviour_view(net, tr, periods.periods, stem=stem))
    return out, [m.name for m in network_modes(net, tr)]


def _listing(names: list[str], limit: int = 12) -> str:
    if not names:
        return "none"
    if len(names) <= limit:
        return ", ".join(names)
    return ", ".join(names[:limit]) + f", ... ({len(names)} modes)"


def emit(views: dict[str, str], out_dir: Path, png: bool, who: str) -> int:
    program = dot_program()
    if program is None:
        sys.stderr.write(f"{who}: warning: Graphviz 'dot' not found; writing .dot files "
                         "only (install graphviz for SVG/PNG)\n")
    from metah_py.progress import progress

    files: dict[str, str | bytes] = {}
    try:
        with progress("drawing", len(views) if program is not None else 0) as bar:
            files = render_images(views, png, program,
                                  on_done=lambda name: bar.advance(1, name))
    except DotError as exc:
        sys.stderr.write(f"{who}: error: {exc}\n")
        return EXIT_ERRORS
    return write_files(who, {out_dir / name: data for name, data in sorted(files.items())},
                       list_paths=True)
