"""The ``mlab2mh`` pipeline: read MissionLab inputs, translate, render, check coverage.

Stages only (diagnostics in, results out, nothing printed): the commands in
:mod:`metah_py.commands` (``translate``, ``network``, ``coverage``, ``profile-skeleton``)
and the robot tools (calibration, mission runs) compose them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from metah_py import codes
from metah_py.behaviors import Coverage
from metah_py.diagnostics import Diagnostics, Span
from metah_py.output import robot_stem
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
from metah_py.translate.profile import Profile, check_names

__all__ = ["Options", "json_networks", "load_deduced_hardware", "load_networks",
           "place_alternatives", "place_hardware", "render", "report_coverage",
           "team_files", "translate_all", "unique_stems", "with_deduced"]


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
        return json_networks(path, diags)
    diags.error(Span(str(path), 1, 1), codes.TRANSLATE_INPUT_KIND,
                f"input must be a .cdl mission, a .cnl network or a .json network, not "
                f"'{path.name}'")
    return []


def json_networks(path: Path, diags: Diagnostics) -> list[Network]:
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


def unique_stems(nets: Sequence[Network]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in nets:
        s = robot_stem(n.module)
        k = seen.get(s, 0) + 1
        seen[s] = k
        out.append(s if k == 1 else f"{s}_{k}")
    return out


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


def load_deduced_hardware(path: Path, diags: Diagnostics) -> object | None:
    """A hardware file (``--hardware``) with its deductions made, or ``None`` (reported)."""
    from metah_py.translate.hardware import deduce, load_hardware

    hw = load_hardware(path, diags)
    return None if hw is None else deduce(hw, diags)


def with_deduced(profile: Profile, hw: object, diags: Diagnostics) -> Profile:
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


def place_hardware(tr: Translation, hw: object, diags: Diagnostics) -> Translation:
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


def place_alternatives(tr: Translation, alts: object) -> Translation:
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


def team_files(mission: Path, trs: Sequence[Translation], robots_on_maps: Sequence[dict[str, str]],
               partial: bool, diags: Diagnostics) -> dict[str, str]:
    """``<mission>_team.mh`` and its map for a multi-robot mission (``--robots-on`` maps
    applied; ``partial``: hardware constraints or alternatives were given, which the team
    model leaves out); {} for one robot. The team model is checked like every robot's
    (printed, parsed back, validated)."""
    from metah_py.translate.team import combine

    robots_on: dict[str, str] = {}
    for m in robots_on_maps:
        for robot, cpu in m.items():
            if robots_on.get(robot, cpu) != cpu:
                diags.error(Span(str(mission), 1, 1), codes.TRANSLATE_BAD_OPTION,
                            f"--robots-on maps robot '{robot}' twice")
            robots_on[robot] = cpu
    if len(trs) < 2:
        if robots_on:
            diags.error(Span(str(mission), 1, 1), codes.TRANSLATE_BAD_OPTION,
                        "--robots-on needs a multi-robot mission; this one has "
                        f"{len(trs)} robot")
        return {}
    names = sorted({tr.network.module for tr in trs})
    for robot in robots_on:
        if not any(robot in (tr.network.module, tr.app_name) for tr in trs):
            diags.error(Span(str(mission), 1, 1), codes.TRANSLATE_BAD_OPTION,
                        f"--robots-on: the mission has no robot '{robot}' (robots: "
                        f"{', '.join(names)})")
    if diags.has_errors:
        return {}
    if partial:
        diags.warning(Span(str(mission), 1, 1), codes.TEAM_PARTIAL,
                      "the team model leaves out the hardware constraints and alternatives "
                      "(they are in each robot's model)")
    stem = robot_stem(mission.stem)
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
        diags.error(Span(str(mission), 1, 1), codes.TRANSLATE_INVALID,
                    f"generated team model does not validate: {d.render()}")
    if check.errors:
        return {}
    return {f"{stem}_team.mh": text,
            f"{stem}_team.map.json": json.dumps(team.team_map(), indent=2) + "\n"}

