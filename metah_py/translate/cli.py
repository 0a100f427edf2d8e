"""``mlab2mh``: MissionLab missions and networks to ``.mh`` models.

::

    mlab2mh translate MISSION.cdl|ROBOT.cnl|NET.json --library DIR --profile P.toml -o OUT
            [--default-period T] [--default-exec-time T]
            [--hardware ROBOT.toml] [--alternatives FILE.toml]
            [--robots-on ROBOT=PROCESSOR[,...]]
    mlab2mh network MISSION.cdl|ROBOT.cnl|NET.json [--library DIR] [--format json|cnl] [-o DIR]

Exit codes: 0 success, 1 model or input errors (``path:line:col: error: message [MLnnn]``
on stderr), 2 usage errors, 70 an internal error (a bug; reported, never a traceback).
Nothing is written unless every robot translated and validated. A multi-robot mission
also gives ``<mission>_team.mh`` (one processor per robot, inter-robot messages over a
wireless-like bus; :mod:`metah_py.translate.team`).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn, TextIO

from metah_py import codes, exit_status
from metah_py.behaviors import Coverage
from metah_py.diagnostics import Diagnostics, Span
from metah_py.model import ExecTime
from metah_py.output import OutputError, robot_stem, write_outputs
from metah_py.translate import cnl
from metah_py.translate.cnl import ProcedureIndex
from metah_py.translate.emit import (
    Namer,
    Options,
    Translation,
    exec_times,
    missing_exec_message,
    translate_network,
)
from metah_py.translate.network import NETWORK_SHAPE, Network, network_from_json, shape_error
from metah_py.translate.periods import located
from metah_py.translate.profile import (
    Profile,
    TimeSyntaxError,
    check_names,
    load_profile,
    parse_exec,
    parse_time,
)

EXIT_OK, EXIT_MODEL, EXIT_USAGE, EXIT_INTERNAL = (exit_status.OK, exit_status.ERRORS,
                                              exit_status.USAGE, exit_status.INTERNAL)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} [{codes.USAGE.code}]\n")


def _time_arg(text: str) -> int:
    try:
        value = parse_time(text)
    except TimeSyntaxError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    if value <= 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be positive")
    return value


def _exec_arg(text: str) -> ExecTime:
    try:
        return parse_exec(text)
    except TimeSyntaxError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _robots_on_arg(text: str) -> dict[str, str]:
    from metah_py.translate.team import parse_robots_on

    try:
        return parse_robots_on(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mlab2mh", description="Translate MissionLab missions into .mh models.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    t = sub.add_parser("translate", help="one .mh model (and .map.json) per robot")
    t.add_argument("input", type=Path, help="mission .cdl, robot .cnl or network .json")
    t.add_argument("--library", type=Path, help="library folder (CDL library, CNL procedures)")
    t.add_argument("--profile", type=Path, required=True, help="timing profile (TOML)")
    t.add_argument("-o", "--output", type=Path, required=True, help="output folder")
    tv = t.add_mutually_exclusive_group()
    tv.add_argument("-q", "--quiet", dest="view", action="store_const", const="quiet",
                    help="errors only (warnings counted), then the files written")
    tv.add_argument("--summary", dest="view", action="store_const", const="summary",
                    help="errors, warnings counted by code, one line per robot")
    t.add_argument("--default-period", type=_time_arg, metavar="TIME",
                   help="period of nodes with no inputs and no profile period, e.g. '1 s'")
    t.add_argument("--default-exec-time", type=_exec_arg, metavar="TIME",
                   help="execution time of procedures the profile does not list")
    t.add_argument("--hardware", type=Path, metavar="ROBOT.toml",
                   help="robot quantities and constraints that deduce critical periods")
    t.add_argument("--alternatives", type=Path, metavar="FILE.toml",
                   help="behaviours and their cheaper substitutes (choice points)")
    t.add_argument("--robots-on", type=_robots_on_arg, metavar="ROBOT=PROCESSOR[,...]",
                   action="append", default=[],
                   help="multi-robot missions: run these robots on these processors of the "
                   "team model (default: one processor per robot)")
    c = sub.add_parser("coverage", help="procedures the networks use vs the behaviour library")
    c.add_argument("inputs", type=Path, nargs="+",
                   help="missions (.cdl), networks (.cnl, .json) or folders of them")
    c.add_argument("--library", type=Path, help="library folder (for .cdl missions)")
    c.add_argument("--format", choices=("text", "json"), default="text")
    n = sub.add_parser("network", help="print the expanded per-robot networks")
    n.add_argument("input", type=Path, help="mission .cdl, robot .cnl or network .json")
    n.add_argument("--library", type=Path, help="library folder")
    n.add_argument("--format", choices=("json", "cnl"), default="json")
    n.add_argument("-o", "--output", type=Path, help="folder: one file per robot")
    k = sub.add_parser("profile-skeleton",
                       help="a complete timing profile (placeholders) for a mission")
    k.add_argument("input", type=Path, help="mission .cdl, robot .cnl or network .json")
    k.add_argument("--library", type=Path, help="library folder (CDL library, CNL procedures)")
    k.add_argument("-o", "--output", type=Path, metavar="PROFILE.toml",
                   help="write the profile here (default: standard output)")
    return p


def _skeleton(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from metah_py.output import OutputError, write_outputs
    from metah_py.translate.skeleton import render_skeleton

    diags = Diagnostics()
    nets = _input_networks(args, diags, err)
    if isinstance(nets, int):
        return nets
    text = render_skeleton(nets, str(args.input))
    _report(diags, err)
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "translate":
            return _translate(args, sys.stdout, sys.stderr)
        if args.command == "coverage":
            return _coverage(args, sys.stdout, sys.stderr)
        if args.command == "profile-skeleton":
            return _skeleton(args, sys.stdout, sys.stderr)
        return _network(args, sys.stdout, sys.stderr)
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a bug: report it, never a traceback
        print(f"mlab2mh: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_INTERNAL


# --------------------------------------------------------------------------- helpers


def _report(diags: Diagnostics, err: TextIO, view: str | None = None) -> None:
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


def _usage(err: TextIO, message: str) -> int:
    print(f"mlab2mh: error: {message} [{codes.USAGE.code}]", file=err)
    return EXIT_USAGE


def load_networks(path: Path, library: Path | None, diags: Diagnostics) -> list[Network]:
    """The per-robot networks of a ``.cdl`` mission, a ``.cnl`` file or a ``.json``
    network (``cnlnet2json/1``, a single network or ``{"networks": [...]}``)."""
    suffix = path.suffix.lower()
    if path.is_dir():
        diags.error(Span(str(path), 1, 1), codes.CNL_IO,
                    "is a directory: give one .cdl mission, .cnl network or .json network "
                    "(mlab2mh coverage takes folders)")
        return []
    if not path.is_file():
        diags.error(Span(str(path), 1, 1), codes.CNL_IO, "input file not found")
        return []
    if suffix == ".cdl":
        if library is None:
            diags.error(Span(str(path), 1, 1), codes.TRANSLATE_BAD_OPTION,
                        "a .cdl mission needs --library DIR")
            return []
        from metah_py.translate.cdl import expand_mission

        nets = expand_mission(path, library, diags)
        if not nets and not diags.has_errors:
            diags.error(Span(str(path), 1, 1), codes.TRANSLATE_NO_NETWORK,
                        "the mission has no robot, so there is nothing to translate")
        return nets
    if suffix == ".cnl":
        net = cnl.read_network(path, diags)
        return [net] if net is not None else []
    if suffix == ".json":
        return _json_networks(path, diags)
    diags.error(Span(str(path), 1, 1), codes.TRANSLATE_INPUT_KIND,
                f"input must be a .cdl mission, a .cnl network or a .json network, not "
                f"'{path.name}'")
    return []


def _json_networks(path: Path, diags: Diagnostics) -> list[Network]:
    """A ``cnlnet2json/1`` network, or ``{"networks": [...]}`` of them; every problem of
    shape is reported with its JSON path (``nodes[3].proc must be a string``)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        diags.error(Span(str(path), 1, 1), codes.CNL_IO,
                    f"cannot read network file: {exc.strerror}")
        return []
    except UnicodeDecodeError as exc:
        diags.error(Span(str(path), 1, 1), codes.CNL_ENCODING,
                    f"network file is not valid UTF-8 text (byte {exc.start})")
        return []
    except json.JSONDecodeError as exc:
        diags.error(Span(str(path), exc.lineno, exc.colno), codes.NETWORK_JSON,
                    f"not a JSON file: {exc.msg}")
        return []
    many = isinstance(data, dict) and "networks" in data
    err = shape_error(data, {"networks": [NETWORK_SHAPE]} if many else NETWORK_SHAPE)
    if err is not None:
        diags.error(Span(str(path), 1, 1), codes.NETWORK_JSON,
                    f"not a cnlnet2json/1 network: {err}")
        return []
    return [network_from_json(d, Span(str(path))) for d in (data["networks"] if many
                                                             else [data])]


def _unique_stems(nets: Sequence[Network]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in nets:
        s = robot_stem(n.module)
        k = seen.get(s, 0) + 1
        seen[s] = k
        out.append(s if k == 1 else f"{s}_{k}")
    return out


def _write_all(out_dir: Path, files: dict[str, str], diags: Diagnostics) -> bool:
    """Write ``files`` (name -> text) into ``out_dir``, all or nothing."""
    try:
        write_outputs({out_dir / name: text for name, text in files.items()})
    except OutputError as exc:
        diags.error(Span(str(out_dir), 1, 1), codes.TRANSLATE_OUTPUT, str(exc))
        return False
    return True


# --------------------------------------------------------------------------- translate


def translate_all(
    nets: Sequence[Network],
    profile: Profile,
    index: ProcedureIndex,
    opts: Options,
    diags: Diagnostics,
) -> list[Translation]:
    """Translate every network; the profile's names are checked against the procedure
    index (when there is one) and the networks. Returns [] if anything failed."""
    known = set(index.procedures) | {n.proc for net in nets for n in net.nodes}
    check_names(profile, known if index.procedures else None,
                {n.name for net in nets for n in net.nodes}, diags)
    # Missing execution times: one error listing every procedure of every robot.
    missing_by_net: dict[str, list[str]] = {}
    times = {}
    for net in nets:
        t, missing = exec_times(net, profile, opts)
        times[id(net)] = t
        if missing:
            missing_by_net[net.module] = missing
    if missing_by_net:
        generated = {p.name for net in nets for p in net.procedures}
        first = next(n for net in nets for n in net.nodes
                     if n.proc in missing_by_net.get(net.module, ()))
        where = located(first.span, nets[0].origin)
        diags.error(where, codes.EXEC_MISSING, missing_exec_message(missing_by_net,
                                                                         generated))
    if missing_by_net:
        from metah_py.translate.periods import derive_periods

        for net in nets:  # report period problems too, all in one run
            derive_periods(net, profile, opts.default_period_ns, diags)
        return []
    out = []
    for net in nets:
        tr = translate_network(net, profile, index, opts, diags, node_times=times[id(net)])
        if tr is not None:
            out.append(tr)
    if diags.has_errors:
        return []
    return out


def render(tr: Translation, diags: Diagnostics) -> str | None:
    """``.mh`` text of a translation through the canonical printer, checked by parsing it
    back and validating (``metah check``)."""
    from metah_py.lang import load_text
    from metah_py.lang.printer import format_system
    from metah_py.validate import validate

    text = format_system(tr.system)
    check = Diagnostics()
    system = load_text(text, f"<{tr.network.module}.mh>", check)
    if system is not None:
        check.extend(validate(system))
    bad = check.errors
    if bad:
        for d in bad:
            diags.error(located(tr.network.origin), codes.TRANSLATE_INVALID,
                        f"generated model of '{tr.network.module}' does not validate: "
                        f"{d.render()}")
        return None
    return text


def _translate(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    diags = Diagnostics()
    if args.library is not None and not args.library.is_dir():
        return _usage(err, f"--library {args.library}: not a folder")
    if args.library is not None and args.input.suffix.lower() == ".cdl":
        from metah_py.translate.cdl.library import check_library

        if not check_library(args.library, diags):  # before reading anything under it
            _report(diags, err)
            return EXIT_MODEL
    profile = load_profile(args.profile, diags)
    hardware = _hardware(args.hardware, profile, diags) if args.hardware else None
    if hardware is not None and profile is not None:
        profile = _with_deduced(profile, hardware, diags)
    alternatives = None
    if args.alternatives:
        from metah_py.translate.alternatives import load_alternatives

        alternatives = load_alternatives(args.alternatives, diags)
    index = cnl.library_index(args.library, diags) if args.library else ProcedureIndex()
    nets = load_networks(args.input, args.library, diags)
    if profile is None or not nets or diags.has_errors:
        _report(diags, err)
        return EXIT_MODEL
    opts = Options(args.default_period, args.default_exec_time)
    trs = translate_all(nets, profile, index, opts, diags)
    if hardware is not None:
        trs = [_place_hardware(tr, hardware, diags) for tr in trs]
    if alternatives:
        trs = [_place_alternatives(tr, alternatives) for tr in trs]
    files: dict[str, str] = {}
    for tr, stem in zip(trs, _unique_stems([t.network for t in trs]), strict=True):
        text = render(tr, diags)
        if text is None:
            continue
        files[f"{stem}.mh"] = text
        files[f"{stem}.map.json"] = json.dumps(tr.name_map(), indent=2, sort_keys=False) + "\n"
    team_files = _team(args, trs, diags) if not diags.has_errors else {}
    files.update(team_files)
    if diags.has_errors or not files:
        _report(diags, err)
        return EXIT_MODEL
    cov = report_coverage([t.network for t in trs], diags)
    if not _write_all(args.output, files, diags):
        _report(diags, err)
        return EXIT_MODEL
    view = getattr(args, "view", None)
    _report(diags, err, view)
    if view != "quiet":
        print(f"mlab2mh: {cov.line()}", file=err)
    if view == "summary":
        for tr, stem in zip(trs, _unique_stems([t.network for t in trs]), strict=True):
            if f"{stem}.mh" not in files:
                continue
            modes = sum(len(a.modes) for a in tr.system.applications)
            print(f"{args.output / (stem + '.mh')}: robot {tr.app_name}: {modes} mode"
                  f"{'s' if modes != 1 else ''}, {len(tr.system.processes)} process"
                  f"{'es' if len(tr.system.processes) != 1 else ''}", file=out)
        for name in team_files:
            if name.endswith(".mh"):
                print(f"{args.output / name}: team of {len(trs)} robots", file=out)
        return EXIT_OK
    for name in files:
        if name.endswith(".mh"):
            print(str(args.output / name), file=out)
    return EXIT_OK


def _team(args: argparse.Namespace, trs: Sequence[Translation],
          diags: Diagnostics) -> dict[str, str]:
    """``<mission>_team.mh`` and its map for a multi-robot mission (``--robots-on``
    applies); {} for one robot."""
    from metah_py.translate.team import combine

    robots_on: dict[str, str] = {}
    for m in args.robots_on:
        for robot, cpu in m.items():
            if robots_on.get(robot, cpu) != cpu:
                diags.error(Span(str(args.input), 1, 1), codes.TRANSLATE_BAD_OPTION,
                            f"--robots-on maps robot '{robot}' twice")
            robots_on[robot] = cpu
    if len(trs) < 2:
        if robots_on:
            diags.error(Span(str(args.input), 1, 1), codes.TRANSLATE_BAD_OPTION,
                        "--robots-on needs a multi-robot mission; this one has "
                        f"{len(trs)} robot")
        return {}
    names = sorted({tr.network.module for tr in trs})
    for robot in robots_on:
        if not any(robot in (tr.network.module, tr.app_name) for tr in trs):
            diags.error(Span(str(args.input), 1, 1), codes.TRANSLATE_BAD_OPTION,
                        f"--robots-on: the mission has no robot '{robot}' (robots: "
                        f"{', '.join(names)})")
    if diags.has_errors:
        return {}
    if args.hardware or args.alternatives:
        diags.warning(Span(str(args.input), 1, 1), codes.TEAM_PARTIAL,
                      "the team model leaves out the hardware constraints and alternatives "
                      "(they are in each robot's model)")
    stem = robot_stem(args.input.stem)
    team = combine(trs, Namer.base(stem), robots_on)
    from metah_py.lang import load_text
    from metah_py.lang.printer import format_system
    from metah_py.validate import validate

    text = format_system(team.system)
    check = Diagnostics()
    system = load_text(text, f"<{stem}_team.mh>", check)
    if system is not None:
        check.extend(validate(system))
    for d in check.errors:
        diags.error(Span(str(args.input), 1, 1), codes.TRANSLATE_INVALID,
                    f"generated team model does not validate: {d.render()}")
    if check.errors:
        return {}
    return {f"{stem}_team.mh": text,
            f"{stem}_team.map.json": json.dumps(team.team_map(), indent=2) + "\n"}


def _hardware(path: Path, profile: Profile | None, diags: Diagnostics) -> object | None:
    from metah_py.translate.hardware import deduce, load_hardware

    hw = load_hardware(path, diags)
    return None if hw is None else deduce(hw, diags)


def _with_deduced(profile: Profile, hw: object, diags: Diagnostics) -> Profile:
    """The profile with the periods the hardware deduces (a period given in both is an
    error: it has one source)."""
    from dataclasses import replace

    from metah_py.translate.hardware import Hardware

    assert isinstance(hw, Hardware)
    procs, nodes = dict(profile.period_procs), dict(profile.period_nodes)
    for d in hw.deductions:
        table, key, where = (procs, d.procedure, "procedures") if d.procedure \
            else (nodes, d.node, "nodes")
        assert key is not None
        if key in table:
            diags.error(profile.span("periods", where, key), codes.HARDWARE_CONFLICT,
                        f"the period of {key} is deduced from the hardware file "
                        f"([deduce.{d.name}] at {d.span}); remove it from [periods.{where}]")
            continue
        table[key] = d.period_ns
    return replace(profile, period_procs=procs, period_nodes=nodes)


def _place_hardware(tr: Translation, hw: object, diags: Diagnostics) -> Translation:
    """The hardware's constants and constraints in the model, on the processes that run
    the deduced nodes."""
    from dataclasses import replace

    from metah_py.translate.hardware import Hardware, place

    assert isinstance(hw, Hardware)
    where: list[tuple[str, str]] = []
    for d in hw.deductions:
        nodes = [n.name for n in tr.network.nodes
                 if (d.procedure is not None and n.proc == d.procedure) or n.name == d.node]
        if not nodes:
            diags.warning(d.span, codes.HARDWARE_UNUSED,
                          f"[deduce.{d.name}]: network '{tr.network.module}' has no node "
                          f"{d.procedure or d.node}; its constraint is left out")
            continue
        procs = sorted({p for p, members in tr.process_members.items()
                        if any(n in members for n in nodes)})
        where += [(d.name, p) for p in procs]
    consts, cons = place(hw, where)
    app = tr.system.applications[0]
    app = replace(app, constants=(*app.constants, *consts) if where else app.constants,
                  constraints=(*app.constraints, *cons))
    return replace(tr, system=replace(tr.system, applications=(app,)))


def _place_alternatives(tr: Translation, alts: object) -> Translation:
    from dataclasses import replace

    from metah_py.translate.alternatives import apply_alternatives

    assert isinstance(alts, list)
    system, _ = apply_alternatives(tr.system, tr.network, tr.node_names,
                                   tr.process_members, alts)
    return replace(tr, system=system)


def report_coverage(nets: Sequence[Network], diags: Diagnostics) -> Coverage:
    """Which procedures of the translated networks the behaviour library implements; one
    warning (ML601) per missing procedure, at its first node: such a model can be
    analysed, but ``metah run --world`` refuses it, naming the procedure."""
    from metah_py.behaviors import coverage

    cov = coverage((n.proc, n.proc in {p.name for p in net.procedures})
                   for net in nets for n in net.nodes)
    for proc in cov.missing:
        net, node = next((net, n) for net in nets for n in net.nodes if n.proc == proc)
        diags.warning(located(node.span, net.origin), codes.BEHAVIOR_MISSING,
                      f"no implementation of MissionLab procedure {proc} in the behaviour "
                      f"library ({cov.used[proc]} node(s), e.g. {node.name}); the model can be "
                      "analysed but not run")
    from metah_py.translate.nodes import const_problems

    for net in nets:
        for bad, inp, msg in const_problems(net):
            diags.warning(located(net.node(bad).span, net.origin), codes.BEHAVIOR_BAD_CONST,
                          f"node {bad}, input {inp}: {msg}; the node cannot run")
    return cov


# --------------------------------------------------------------------------- coverage


def _coverage(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """The table of procedures used by the given networks vs implemented ones."""
    from metah_py.behaviors import FSA_KEY, coverage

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
        _report(diags, err)
        return EXIT_MODEL
    cov = coverage(uses)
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


# --------------------------------------------------------------------------- network


def _input_networks(args: argparse.Namespace, diags: Diagnostics,
                    err: TextIO) -> list[Network] | int:
    """The networks of ``args.input`` (with ``args.library``), or the exit status after
    reporting why there are none."""
    if args.library is not None and not args.library.is_dir():
        return _usage(err, f"--library {args.library}: not a folder")
    nets = load_networks(args.input, args.library, diags)
    if not nets or diags.has_errors:
        _report(diags, err)
        return EXIT_MODEL
    return nets


def _network(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    diags = Diagnostics()
    nets = _input_networks(args, diags, err)
    if isinstance(nets, int):
        return nets
    _report(diags, err)
    if args.format == "json":
        doc = json.dumps({"schema": "mlab2mh-network/1",
                          "networks": [n.to_json() for n in nets]}, indent=2) + "\n"
        if args.output is None:
            out.write(doc)
            return EXIT_OK
        name = robot_stem(args.input.stem) + ".json"
        return EXIT_OK if _write_all(args.output, {name: doc}, diags) else _fail(diags, err)
    try:
        write_cnl = importlib.import_module("metah_py.translate.cnl_writer").write_cnl
    except (ImportError, AttributeError):
        print("mlab2mh: error: CNL output is not available in this build (no cnl_writer) "
              f"[{codes.USAGE.code}]", file=err)
        return EXIT_USAGE
    texts = {f"{stem}.cnl": str(write_cnl(n)) for n, stem in zip(nets, _unique_stems(nets),
                                                              strict=True)}
    if args.output is None:
        out.write("".join(texts.values()))
        return EXIT_OK
    return EXIT_OK if _write_all(args.output, texts, diags) else _fail(diags, err)


def _fail(diags: Diagnostics, err: TextIO) -> int:
    _report(diags, err)
    return EXIT_MODEL
