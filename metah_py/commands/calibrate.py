"""``metah calibrate``: measure node execution times on this machine and write the timing
profile ``mlab2mh translate --profile`` reads.

::

    metah calibrate MODEL.mh | MISSION.cdl ... -o PROFILE.toml [--profile BASE.toml]
              [--library DIR] [--world FILE.ovl] [--robot ROBOT.toml] [--duration T]
              [--warmup N] [--margin F] [--speed-factor F] [--per-node]
              [--overhead T | --probe T] [--format text|json]

Each input is driven through a world by the virtual-time executor while every node call
is timed (``metah_py/sim/calibrate.py``, ``docs/robot.md``). A ``.mh`` input is a model
``mlab2mh translate`` wrote (its ``.map.json`` beside it); a ``.cdl`` mission is
translated in memory with ``--profile`` (its periods and processor; the library from
``--library``, default the ``library/`` folder beside the mission's ``cdl/`` tree).

Exit status: 0 written; 1 input errors (located, all at once; nothing written); 2 usage
errors; 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_OK,
    UsageError,
    distinct_outputs,
    load_model,
    positive_time,
    print_diagnostics,
)
from metah_py.diagnostics import Diagnostics, Span
from metah_py.model import ExecTime, System
from metah_py.output import OutputError, write_outputs
from metah_py.progress import progress

__all__ = ["add_parser", "run"]

DEFAULT_DURATION = "60 s"
DEFAULT_PROBE = "1 s"
SCHEMA = "metah-calibrate/1"


def add_parser(sub: Any) -> None:
    p = sub.add_parser("calibrate", help="measure node execution times on this machine and "
                       "write a timing profile (mlab2mh translate --profile)")
    p.add_argument("inputs", metavar="MODEL.mh|MISSION.cdl", nargs="+")
    p.add_argument("-o", "--output", metavar="PROFILE.toml", type=Path, required=True)
    p.add_argument("--profile", metavar="BASE.toml", type=Path,
                   help="base profile: processor, periods, and the times of procedures no "
                   "drive exercises (required for .cdl missions)")
    p.add_argument("--library", metavar="DIR", type=Path, help="MissionLab library (.cdl)")
    p.add_argument("--world", metavar="FILE.ovl", type=Path,
                   help="world to drive in (default: the mission's world in the shared "
                   "corpus, docs/robot.md)")
    p.add_argument("--robot", metavar="ROBOT.toml", type=Path, help="robot parameters")
    p.add_argument("--duration", metavar="TIME", default=DEFAULT_DURATION,
                   help=f"virtual time each mission is driven (default {DEFAULT_DURATION})")
    p.add_argument("--warmup", metavar="N", type=int, default=5,
                   help="first calls of each node not kept (default 5)")
    p.add_argument("--margin", metavar="F", type=float, default=None,
                   help="budget = measured max x F (default 1.5)")
    p.add_argument("--speed-factor", metavar="F", type=float, default=1.0,
                   help="the target processor is F times slower than this machine")
    p.add_argument("--per-node", action="store_true",
                   help="also write [execution.nodes] (one entry per MissionLab node)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--overhead", metavar="TIME",
                   help="per-job dispatch overhead to write (skip measuring it)")
    g.add_argument("--probe", metavar="TIME", default=DEFAULT_PROBE,
                   help=f"how long to measure the runtime's per-job overhead (default "
                   f"{DEFAULT_PROBE})")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


class _Input:
    def __init__(self, path: Path, system: System, node_config: dict[str, dict[str, Any]],
                 names: dict[str, str], world: Path) -> None:
        self.path = path
        self.system = system
        self.node_config = node_config
        self.names = names
        self.world = world


def _corpus_world(path: Path) -> Path | None:
    """The corpus world of a mission under ``.../cdl/`` (with ``.../overlays/``)."""
    from metah_py.sim.missions import pick_world

    parts = path.resolve().parts
    if "cdl" not in parts:
        return None
    i = len(parts) - 1 - parts[::-1].index("cdl")
    root = Path(*parts[:i])
    if not (root / "overlays").is_dir():
        return None
    return pick_world(root, str(Path(*parts[i + 1:])))


def _from_mh(path: Path, args: argparse.Namespace, diags: Diagnostics) -> _Input | None:
    from metah_py.sim.drive import load_node_config

    system = load_model(str(path), "calibrate")
    if isinstance(system, int):
        return None
    cfg = load_node_config(path, diags)
    names: dict[str, str] = {}
    world = args.world
    side = path.with_suffix(".map.json")
    if side.is_file():
        try:
            doc = json.loads(side.read_text(encoding="utf-8"))
            names = dict(doc.get("nodes", {}))
            if world is None and doc.get("origin"):
                world = _corpus_world(Path(doc["origin"]))
        except (OSError, ValueError, AttributeError):
            pass  # load_node_config reported it
    if world is None:
        world = _corpus_world(path)
    if world is None:
        diags.error(Span(str(path), 1, 1), codes.CALIBRATE_INPUT,
                    "no world to drive this model in: give --world FILE.ovl")
        return None
    return _Input(path, system, cfg, names, world)


def _from_cdl(path: Path, args: argparse.Namespace, diags: Diagnostics) -> list[_Input]:
    from metah_py.translate import cnl
    from metah_py.translate.emit import Options
    from metah_py.translate.pipeline import load_networks, translate_all
    from metah_py.translate.profile import load_profile

    if args.profile is None:
        diags.error(Span(str(path), 1, 1), codes.CALIBRATE_INPUT,
                    "a .cdl mission is translated with a base profile: give --profile "
                    "BASE.toml (its periods and processor)")
        return []
    lib = args.library
    if lib is None:
        parts = path.resolve().parts
        if "cdl" in parts:
            i = len(parts) - 1 - parts[::-1].index("cdl")
            cand = Path(*parts[:i]) / "library"
            lib = cand if cand.is_dir() else None
    if lib is None:
        diags.error(Span(str(path), 1, 1), codes.CALIBRATE_INPUT,
                    "a .cdl mission needs --library DIR")
        return []
    prof = load_profile(args.profile, diags)
    nets = load_networks(path, lib, diags)
    if prof is None or not nets:
        return []
    trs = translate_all(nets, prof, cnl.library_index(lib, diags), Options(), diags)
    world = args.world or _corpus_world(path)
    if world is None:
        diags.error(Span(str(path), 1, 1), codes.CALIBRATE_INPUT,
                    "no world to drive this mission in: give --world FILE.ovl")
        return []
    return [_Input(path, tr.system, tr.node_config,
                   {ident: orig for orig, ident in tr.node_names.items()}, world)
            for tr in trs]


class _Bar:
    """Simulated seconds of one calibration run, through the one progress helper
    (:mod:`metah_py.progress`: a terminal's stderr only, after a second, erased at the
    end; ``METAH_PROGRESS`` overrides)."""

    def __init__(self, label: str) -> None:
        self.bar = progress(f"calibrating {label} (simulated s)")

    def __call__(self, t: int, total: int) -> None:
        self.bar.total = -(-total // 10**9)
        step = t // 10**9 - self.bar.done
        if step > 0:
            self.bar.advance(step)

    def done(self) -> None:
        self.bar.close()


def run(args: argparse.Namespace) -> int:
    from metah_py.runtime.monitor import fmt_ns
    from metah_py.sim import build_simulator, load_world
    from metah_py.sim.calibrate import DEFAULT_MARGIN, NodeTiming, calibrate_model
    from metah_py.sim.lockstep import ExecutorError
    from metah_py.translate.profile import Profile, dump_profile, load_profile

    duration = positive_time("calibrate", "--duration", args.duration)
    assert duration is not None
    margin = DEFAULT_MARGIN if args.margin is None else args.margin
    if margin < 1.0:
        raise UsageError("calibrate", f"--margin must be at least 1 [{codes.USAGE}]")
    if args.speed_factor <= 0:
        raise UsageError("calibrate", f"--speed-factor must be positive [{codes.USAGE}]")
    if args.warmup < 0:
        raise UsageError("calibrate", f"--warmup must not be negative [{codes.USAGE}]")
    overhead = None
    if args.overhead is not None:
        from metah_py.lang.times import TimeError, parse_time

        try:
            overhead = parse_time(args.overhead)
        except TimeError as exc:
            raise UsageError("calibrate", f"--overhead: {exc} [{exc.code}]") from None
    probe = positive_time("calibrate", "--probe", args.probe)
    distinct_outputs("calibrate", {"-o": args.output}, tuple(args.inputs))

    diags = Diagnostics()
    base: Profile | None = None
    if args.profile is not None:
        base = load_profile(args.profile, diags)
    inputs: list[_Input] = []
    for text in args.inputs:
        path = Path(text)
        if path.suffix.lower() == ".cdl":
            inputs += _from_cdl(path, args, diags)
        elif path.suffix.lower() == ".mh":
            got = _from_mh(path, args, diags)
            if got is not None:
                inputs.append(got)
            elif not diags.has_errors:
                return EXIT_ERRORS  # load_model printed the model's errors
        else:
            diags.error(Span(text, 1, 1), codes.CALIBRATE_INPUT,
                        "expected a model (.mh) or a MissionLab mission (.cdl)")
    if diags.has_errors or not inputs:
        print_diagnostics(list(diags))
        return EXIT_ERRORS

    timings: list[tuple[_Input, dict[str, NodeTiming], int, int]] = []
    for inp in inputs:
        wd = Diagnostics()
        world = load_world(inp.world, args.robot, wd)
        sim = build_simulator(*world, wd) if world is not None else None
        if sim is None or wd.has_errors:
            diags.extend(wd)
            continue
        bar = _Bar(inp.path.name)
        t0 = time.monotonic_ns()
        try:
            nodes, reached = calibrate_model(inp.system, inp.node_config, inp.names, sim,
                                             duration, warmup=args.warmup,
                                             seed=world[1].seed if world else 0,
                                             progress=bar)
        except ExecutorError as exc:
            bar.done()
            diags.error(Span(str(inp.path), 1, 1), codes.CALIBRATE_NODE, str(exc))
            continue
        bar.done()
        timings.append((inp, nodes, reached, time.monotonic_ns() - t0))
    if diags.has_errors:
        print_diagnostics(list(diags))
        return EXIT_ERRORS

    if overhead is None:
        from metah_py.runtime import measure_overhead

        assert probe is not None
        overhead = measure_overhead(probe)

    # the profile: per procedure the largest budget; FSA procedures share "fsa"
    procs: dict[str, int] = {}
    fsa: int | None = None
    per_node: dict[str, ExecTime] = {}
    unmeasured: set[str] = set()
    for _, nodes, _, _ in timings:
        for nt in nodes.values():
            b = nt.budget(margin, args.speed_factor)
            if b is None:
                unmeasured.add(nt.procedure)
                continue
            per_node[nt.original] = ExecTime(worst=b)
            if nt.procedure == "<FSA>":
                fsa = max(fsa or 0, b)
            else:
                procs[nt.procedure] = max(procs.get(nt.procedure, 0), b)
    kept = {k: v for k, v in (base.exec_procs if base else {}).items() if k not in procs}
    never = sorted(p for p in unmeasured if p not in procs and p != "<FSA>")
    processor = base.processor if base is not None else _processor_of(inputs[0].system)
    profile = Profile(
        processor=replace(processor, dispatch_overhead_ns=overhead),
        fsa_exec=ExecTime(worst=fsa) if fsa is not None else (base.fsa_exec if base else None),
        exec_procs={**kept, **{k: ExecTime(worst=v) for k, v in procs.items()}},
        exec_nodes=per_node if args.per_node else {},
        period_procs=dict(base.period_procs) if base else {},
        period_nodes=dict(base.period_nodes) if base else {},
    )
    header = [f"mlab2mh timing profile written by metah calibrate "
              f"({time.strftime('%Y-%m-%d', time.gmtime())}).",
              f"Budgets: measured max x {margin:g} (margin) x {args.speed_factor:g} "
              "(speed factor of the target processor), CPU time on this machine;",
              f"dispatch_overhead: measured per-job runtime overhead "
              f"({'given with --overhead' if args.overhead is not None else 'measured'}).",
              "Missions driven: " + ", ".join(
                  f"{inp.path.name} in {inp.world.name} ({reached / 1e9:.0f} s)"
                  for inp, _, reached, _ in timings) + "."]
    if kept:
        header.append("Not measured (kept from the base profile): "
                      + ", ".join(sorted(kept)) + ".")
    if never:
        header.append("Never run by these drives: " + ", ".join(never) + ".")
    import textwrap

    text = dump_profile(profile, "\n".join(textwrap.fill(h, 86, subsequent_indent="  ")
                                           for h in header))
    try:
        write_outputs({args.output: text})
    except OutputError as exc:
        sys.stderr.write(f"metah calibrate: error: {exc}\n")
        return EXIT_ERRORS

    if args.format == "json":
        doc = {"schema": SCHEMA, "profile": str(args.output), "margin": margin,
               "speed_factor": args.speed_factor, "dispatch_overhead_ns": overhead,
               "inputs": [_json(inp, nodes, reached, wall, margin, args.speed_factor)
                          for inp, nodes, reached, wall in timings],
               "procedures": {k: v.worst for k, v in sorted(profile.exec_procs.items())},
               "fsa_ns": profile.fsa_exec.worst if profile.fsa_exec else None,
               "kept_from_base": sorted(kept), "never_run": never}
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return EXIT_OK
    for inp, nodes, reached, wall in timings:
        sys.stdout.write(f"{inp.path} in {inp.world} ({reached / 1e9:.0f} s driven, "
                         f"calibration wall time {wall / 1e9:.2f} s):\n")
        rows = [["node", "procedure", "process", "samples", "max", "p99", "mean", "budget",
                 "pWCET", "(95% up)"]]
        for nt in sorted(nodes.values(), key=lambda n: (n.process, n.node)):
            rows.append([nt.original, nt.procedure, nt.process, str(len(nt.samples)),
                         fmt_ns(nt.max_ns), fmt_ns(nt.p99_ns), fmt_ns(nt.mean_ns),
                         fmt_ns(nt.budget(margin, args.speed_factor)),
                         fmt_ns(nt.pwcet(args.speed_factor)),
                         fmt_ns(nt.pwcet_upper(args.speed_factor))])
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        for k, row in enumerate(rows):
            cells = [c.ljust(w) if i < 3 else c.rjust(w)
                     for i, (c, w) in enumerate(zip(row, widths, strict=True))]
            sys.stdout.write("  " + "  ".join(cells).rstrip() + "\n")
            if k == 0:
                sys.stdout.write("  " + "  ".join("-" * w for w in widths) + "\n")
    sys.stdout.write(f"dispatch_overhead {fmt_ns(overhead)} per job; "
                     f"{len(profile.exec_procs)} procedures"
                     + (f" ({len(kept)} kept from the base profile)" if kept else "")
                     + f"; written to {args.output}\n")
    return EXIT_OK


def _processor_of(system: System) -> Any:
    from metah_py.translate.profile import ProcessorSpec

    cpu = system.processors[0] if system.processors else None
    if cpu is None:
        return ProcessorSpec()
    return ProcessorSpec(cpu.name, cpu.scheduling, cpu.context_switch_ns,
                         cpu.dispatch_overhead_ns)


def _json(inp: _Input, nodes: dict[str, Any], reached: int, wall: int, margin: float,
          speed: float) -> dict[str, Any]:
    return {"input": str(inp.path), "world": str(inp.world), "driven_ns": reached,
            "wall_time_ns": wall,
            "nodes": [{"node": nt.node, "original": nt.original, "procedure": nt.procedure,
                       "process": nt.process, "samples": len(nt.samples),
                       "max_ns": nt.max_ns, "p99_ns": nt.p99_ns, "mean_ns": nt.mean_ns,
                       "budget_ns": nt.budget(margin, speed),
                       "pwcet_ns": nt.pwcet(speed),
                       "pwcet_upper95_ns": nt.pwcet_upper(speed)}
                      for nt in sorted(nodes.values(), key=lambda n: (n.process, n.node))]}
