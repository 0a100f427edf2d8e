"""``metah run MODEL``: generate the model's runtime (in memory) and execute it, then
compare what was measured with what the analysis predicted.

::

    metah run MODEL.mh [--app A] [--mode M] --duration T [--impl MODULE]
              [--synthetic [--draw worst|random] [--seed N]] [--isolation process|none]
              [--trace FILE] [--format text|json] [--spin T] [--wait sleep|select|epoll]
              [--clock real|virtual] [--share-cores] [--no-realtime]
    metah run MODEL.mh --world FILE.ovl [--robot ROBOT.toml] [--until final]
              [--duration T] [--trajectory FILE.json] [--plot FILE.svg] [...]

With ``--world`` the model drives the simulated robot through a MissionLab overlay
(``docs/robot.md``): the JSON adds ``world`` and ``robots`` (per robot
``final_state_reached``, ``collisions``, ``states_visited``, ``distance_m``, ...)
beside the timing results; ``--duration`` defaults to 120 s.

Exit status: 0 every measured figure within the analysis; 5 the run missed deadlines,
overran, or measured more than the model declares (the findings say which figure and by
how much); 1 model errors, missing or unimportable implementations, unwritable trace;
2 usage errors (bad duration, unknown mode or application, too few cores); 130
interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.commands.common import (
    EXIT_ERRORS,
    EXIT_USAGE,
    load_model,
    positive_time,
    refuse_event_triggered,
    usage_error,
)
from metah_py.lang.times import TimeError, parse_time
from metah_py.output import OutputError, write_outputs

__all__ = ["add_parser", "main_for", "run"]

PROGRESS_MIN_NS = 3_000_000_000
"""Runs at least this long show live progress on a terminal."""
WORLD_DURATION = "120 s"
"""``--duration`` of a ``--world`` run when none is given."""


def _options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mode", metavar="MODE", help="initial mode (default: the initial mode)")
    p.add_argument("--duration", metavar="TIME",
                   help="how long to release jobs, e.g. '5 s' or 5s (required without "
                   f"--world; with it, default {WORLD_DURATION})")
    p.add_argument("--impl", metavar="MODULE",
                   help="module with the node functions the model does not name "
                   "(IMPLEMENTATIONS table, or functions <process>_<node>)")
    p.add_argument("--synthetic", action="store_true",
                   help="no user code: every node busy-waits its declared execution time")
    p.add_argument("--draw", choices=("worst", "random"), default="worst",
                   help="with --synthetic: the worst case (default) or a seeded draw in "
                   "best .. worst")
    p.add_argument("--seed", type=int, default=0, help="seed of --draw random")
    p.add_argument("--isolation", choices=("process", "none"),
                   help="process: one OS process per rate group, SCHED_FIFO, fully "
                   "preemptive (default with several rate groups); none: one interpreter, "
                   "preemption between nodes")
    p.add_argument("--trace", metavar="FILE", type=Path,
                   help="write a Chrome trace of the run (opens in Perfetto)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--spin", metavar="TIME", default="0 us",
                   help="busy-wait this long before each release (lower lateness, costs CPU)")
    p.add_argument("--wait", choices=("sleep", "select", "epoll"), default="sleep",
                   help="how the dispatcher waits for a release (see docs/runtime.md)")
    p.add_argument("--clock", choices=("real", "virtual"), default="real",
                   help="virtual: time advances by the declared execution times "
                   "(one processor; deterministic and instant; with --isolation process "
                   "fully preemptive)")
    p.add_argument("--unproven-changes", action="store_true",
                   help="run although a declared mode transition is not proven for this "
                   "way of running (each executed one is a finding; default: MH567)")
    p.add_argument("--share-cores", action="store_true",
                   help="run even when the model has more processors than cores")
    p.add_argument("--no-realtime", action="store_true",
                   help="do not ask for SCHED_FIFO, CPU affinity or the RLIMIT_RTTIME backstop")
    z = p.add_argument_group("distribution (docs/distribution.md)")
    z.add_argument("--processor", metavar="NAME",
                   help="run only this processor's processes; connections with the other "
                   "processors travel over Zenoh")
    z.add_argument("--zenoh", action="store_true",
                   help="run every processor of the model as its own OS process on this "
                   "machine, connected through Zenoh on loopback")
    z.add_argument("--zenoh-listen", metavar="ENDPOINT", action="append", default=[],
                   help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    z.add_argument("--zenoh-connect", metavar="ENDPOINT", action="append", default=[],
                   help="Zenoh peer or router to connect to (repeatable)")
    z.add_argument("--zenoh-config", metavar="FILE.json5",
                   help="a Zenoh configuration file (router mode, TLS ...)")
    z.add_argument("--epoch", metavar="NS", type=int,
                   help="time 0 of the run as time.monotonic_ns() (one machine; default: "
                   "agreed over Zenoh with the other processors' runtimes)")
    z.add_argument("--epoch-from-stdin", action="store_true", help=argparse.SUPPRESS)


def add_parser(sub: Any) -> None:
    p = sub.add_parser("run", help="execute the model (generated runtime) and compare with "
                       "the analysis")
    p.add_argument("file", metavar="MODEL")
    p.add_argument("--app", metavar="APP", help="application to run (default: the first)")
    _options(p)
    w = p.add_argument_group("robot simulator (docs/robot.md)")
    w.add_argument("--world", metavar="FILE.ovl", type=Path,
                   help="drive the simulated robot through this MissionLab overlay")
    w.add_argument("--robot", metavar="ROBOT.toml", type=Path,
                   help="robot and world parameters (default: a Pioneer-like robot at the "
                   "overlay's StartPlace)")
    w.add_argument("--until", choices=("final", "complete"),
                   help="final: stop releasing jobs once the mission reaches its final FSA "
                   "state (or halts); complete: also once a mission without a final state "
                   "has completed its cycle (docs/robot.md)")
    w.add_argument("--trajectory", metavar="FILE.json", type=Path,
                   help="write the trajectory, events and commands (JSON)")
    w.add_argument("--plot", metavar="FILE.svg", type=Path,
                   help="write an SVG picture of the run")
    p.set_defaults(run=run)


def _err(message: str) -> None:
    sys.stderr.write(f"metah run: error: {message}\n")


def _duration(text: str | None) -> int:
    if text is None:
        from metah_py.commands.common import UsageError

        raise UsageError("run", f"--duration is required (without --world) [{codes.USAGE}]")
    value = positive_time("run", "--duration", _with_space(text))
    assert value is not None
    return value


def _with_space(text: str) -> str:
    """Accept ``5s`` and ``100ms`` as well as ``5 s``."""
    t = text.strip()
    for unit in ("ns", "us", "ms", "s"):
        if t.endswith(unit) and not t.endswith(" " + unit):
            head = t[: -len(unit)]
            if head and (head[-1].isdigit() or head[-1] == "."):
                return f"{head} {unit}"
    return t


def _spin(text: str) -> int:
    try:
        return parse_time(_with_space(text))
    except TimeError as exc:
        from metah_py.commands.common import UsageError

        raise UsageError("run", f"--spin: {exc} [{exc.code}]") from None


class _Progress:
    def __init__(self) -> None:
        self.shown = False

    def __call__(self, p: Any) -> None:
        from metah_py.runtime.monitor import fmt_ns

        self.shown = True
        sys.stderr.write(f"\r  {fmt_ns(max(0, min(p.now_ns, p.duration_ns)))} / "
                         f"{fmt_ns(p.duration_ns)}   jobs {p.jobs}   misses {p.misses}   ")
        sys.stderr.flush()

    def done(self) -> None:
        if self.shown:
            sys.stderr.write("\r" + " " * 70 + "\r")
            sys.stderr.flush()


READY = "metah-run: ready"
"""What a ``--processor`` child of ``metah run --zenoh`` writes on stderr when its Zenoh
session is up and its peers are alive; the launcher answers with the epoch on stdin."""


STARTED = "metah-run: started, epoch"
"""What a ``--processor`` runtime writes on stderr when it starts releasing jobs, with its
epoch as a ``time.monotonic_ns()`` value."""


def _rendezvous() -> int:
    sys.stderr.write(READY + "\n")
    sys.stderr.flush()
    return int(sys.stdin.readline())


def execute(app: Any, args: argparse.Namespace, world: Any = None) -> int:
    """Run an application spec with the parsed options; print; exit status. ``world``: a
    prepared :class:`metah_py.sim.drive.WorldRun` (``--world``)."""
    from metah_py.runtime import RunError, RunOptions
    from metah_py.runtime import run as run_app

    duration = _duration(args.duration)
    progress = _Progress() if (sys.stderr.isatty() and duration >= PROGRESS_MIN_NS
                               and args.format == "text") else None
    if args.zenoh and args.processor is None:
        from metah_py.commands.run_zenoh import launch

        if getattr(args, "file", None) is None:
            _err(f"--zenoh needs the model file: metah run MODEL --zenoh [{codes.USAGE}]")
            return EXIT_USAGE
        return launch(app, args)
    zenoh = None
    if args.processor is not None:
        from metah_py.runtime.zenoh_link import ZenohOptions

        zenoh = ZenohOptions(tuple(args.zenoh_listen), tuple(args.zenoh_connect),
                             args.zenoh_config,
                             clock_skew_ns=getattr(args, "clock_skew_ns", 0))
    ready = _rendezvous if getattr(args, "epoch_from_stdin", False) else None
    opts = RunOptions(duration_ns=duration, mode=args.mode, isolation=args.isolation,
                      processor=args.processor, zenoh=zenoh, epoch_ns=args.epoch,
                      ready=ready,
                      synthetic=args.draw if args.synthetic else None, seed=args.seed,
                      impl=args.impl,
                      clock=args.clock, spin_ns=_spin(args.spin), wait=args.wait,
                      unproven_changes=getattr(args, "unproven_changes", False),
                      realtime=not args.no_realtime, share_cores=args.share_cores,
                      progress=progress, trace=args.trace is not None)
    if args.processor is not None:
        from dataclasses import replace

        def started(h: Any) -> None:  # the epoch, at once: tools driving runtimes wait on it
            sys.stderr.write(f"{STARTED} {h.clock.epoch_ns}\n")
            sys.stderr.flush()

        opts = replace(opts, on_start=started)
    devices: dict[str, object] = {}
    node_config: dict[str, dict[str, object]] = {}
    if world is not None:
        from dataclasses import replace

        devices = {"robot": world.device}
        node_config = world.config
        handles: list[Any] = []
        until_mode = getattr(args, "until", None)

        def start(h: Any) -> None:
            handles.append(h)
            world.use_clock(h.now_ns)

        def until() -> bool:  # polled between jobs: advance the world off the jobs' time
            if handles:
                world.tick(handles[0].now_ns())
            if until_mode == "complete":
                return bool(world.device.complete())
            return until_mode == "final" and bool(world.device.finished())

        opts = replace(opts, on_start=start, until=until)
    if args.impl is not None and "" not in sys.path:
        sys.path.insert(0, "")  # --impl nodes: the current folder, as python -m does
    try:
        result = run_app(app, devices=devices, node_config=node_config, options=opts)
    except RunError as exc:
        if progress is not None:
            progress.done()
        if exc.located:
            for line in exc.located:
                sys.stderr.write(line + "\n")
        else:
            _err(f"{exc} [{exc.code}]")
        return exc.exit_status
    if progress is not None:
        progress.done()
    for note in result.notices:
        sys.stderr.write(f"metah run: {note.rstrip()}\n")
    files: dict[Path, str | bytes] = {}
    trace: dict[str, Any] | None = None
    if args.trace is not None:
        trace = result.chrome_trace()
    if world is not None:
        from metah_py.sim.drive import robot_trace_events, trajectory_json, with_world

        result = with_world(result, world)
        if trace is not None:
            trace["traceEvents"] += robot_trace_events(world, len(result.app.processors) + 1)
        if getattr(args, "trajectory", None) is not None:
            files[args.trajectory] = json.dumps(trajectory_json(world), indent=1) + "\n"
        if getattr(args, "plot", None) is not None:
            from metah_py.sim.plot import render_svg

            files[args.plot] = render_svg(world.sim, f"{result.app.name} in {world.world}")
    if trace is not None and args.trace is not None:
        files[args.trace] = json.dumps(trace, indent=1) + "\n"
    if files:
        try:
            write_outputs(files)
        except OutputError as exc:
            _err(str(exc))
            return EXIT_ERRORS
    if args.format == "json":
        sys.stdout.write(json.dumps(result.to_json(), indent=2) + "\n")
    else:
        sys.stdout.write(result.render_text())
        if world is not None:
            from metah_py.sim.drive import render_robots

            sys.stdout.write(render_robots(world))
    return result.exit_status


def run(args: argparse.Namespace) -> int:
    from metah_py.runtime import RunError
    from metah_py.runtime.generated import import_wiring

    if args.world is None:
        for opt in ("robot", "until", "trajectory", "plot"):
            if getattr(args, opt) is not None:
                return usage_error("run", f"--{opt} needs --world [{codes.USAGE}]")
    elif args.duration is None:
        args.duration = WORLD_DURATION
    _duration(args.duration)  # usage errors before anything else
    if args.world is not None and args.synthetic:
        return usage_error("run", f"--world runs the model's node implementations; "
                           f"--synthetic has none [{codes.USAGE}]")
    system = load_model(args.file, "run")
    if isinstance(system, int):
        return system
    refused = refuse_event_triggered(system, "run")
    if refused is not None:
        return refused
    args.clock_skew_ns = next((a.clock_skew_ns for a in system.applications
                               if args.app in (None, a.name)), 0)
    world = None
    if args.world is not None:
        if args.isolation is None and len(system.processors) <= 1:
            # The simulator stands in for the robot's drivers, which a node calls
            # directly: in one interpreter a call costs what calibration measured; across
            # OS processes each one would be a round trip to the host (docs/robot.md).
            # On the virtual clock one interpreter runs fully preemptive as well, the
            # semantics whose mode changes the analysis proves (docs/runtime.md).
            args.isolation = "process" if args.clock == "virtual" else "none"
        from metah_py.commands.common import print_diagnostics
        from metah_py.diagnostics import Diagnostics
        from metah_py.sim.drive import WorldRun

        diags = Diagnostics()
        world = WorldRun.prepare(system, Path(args.file), args.world, args.robot, diags)
        print_diagnostics(list(diags))
        if world is None or diags.has_errors:
            return EXIT_ERRORS
    from metah_py.generate.runtime import package_name, runtime_package
    from metah_py.runtime.build import build_application

    try:
        spec = build_application(system, args.app)
    except KeyError as exc:
        return usage_error("run", f"{exc.args[0]} [{codes.USAGE}]")
    pkg = package_name(spec)
    try:
        app = import_wiring(runtime_package(spec, pkg)[f"{pkg}/wiring.py"], pkg)
    except RunError as exc:  # pragma: no cover - generated code always imports
        _err(str(exc))
        return EXIT_ERRORS
    return execute(app, args, world)


def main_for(app: Any, argv: Sequence[str]) -> int:
    """Entry point of a generated package (``python -m PKG``): ``metah run``'s options."""
    from metah_py.cli import _Parser
    from metah_py.commands.common import UsageError

    parser = _Parser(prog=f"python -m {app.name}",
                     description=f"Run application {app.name} (generated by metah gen "
                     "runtime).")
    _options(parser)
    try:
        args = parser.parse_args(list(argv))
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    args.trace = args.trace
    try:
        return execute(app, args)
    except UsageError as exc:
        return usage_error(exc.command, str(exc))
    except KeyboardInterrupt:
        return 130
