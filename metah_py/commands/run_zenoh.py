"""``metah run MODEL --zenoh``: one runtime per processor, each its own OS process on this
machine (pinned to its own core when there are enough), connected through Zenoh on
loopback; they share one epoch. Each prints its own report; the exit status is the
worst of theirs (``docs/distribution.md``, "Deployment")."""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from typing import Any

__all__ = ["launch"]

EPOCH_MARGIN_NS = 300_000_000
"""From the rendezvous (every child ready) to the common epoch."""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _passed_on(args: argparse.Namespace) -> list[str]:
    out = ["--duration", args.duration, "--format", args.format]
    if args.app:
        out += ["--app", args.app]
    if args.mode:
        out += ["--mode", args.mode]
    if args.synthetic:
        out += ["--synthetic", "--draw", args.draw, "--seed", str(args.seed)]
    if args.impl:
        out += ["--impl", args.impl]
    if args.no_realtime:
        out.append("--no-realtime")
    if args.spin:
        out += ["--spin", args.spin]
    out += ["--wait", args.wait]
    return out


def launch(app: Any, args: argparse.Namespace) -> int:
    from metah_py.commands.run import READY

    names = [p.name for p in app.processors]
    ports = [_free_port() for _ in names]
    allowed = sorted(os.sched_getaffinity(0))
    children = []
    for k, name in enumerate(names):
        cmd = [sys.executable, "-c",
               "import sys; from metah_py.cli import main; sys.exit(main(sys.argv[1:]))",
               "run", args.file, "--processor", name, "--epoch-from-stdin",
               "--zenoh-listen", f"tcp/127.0.0.1:{ports[k]}",
               *[x for j in range(k) for x in ("--zenoh-connect",
                                               f"tcp/127.0.0.1:{ports[j]}")],
               *_passed_on(args)]
        core = allowed[-1 - (k % len(allowed))]

        def pin(core: int = core) -> None:
            if len(allowed) >= len(names):
                os.sched_setaffinity(0, {core})

        children.append(subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE, text=True,
                                         preexec_fn=pin))
    # rendezvous: every child has its session up and its peers alive; then one epoch
    early: list[list[str]] = [[] for _ in children]
    for k, child in enumerate(children):
        assert child.stderr is not None
        for line in child.stderr:
            if line.rstrip("\n") == READY:
                break
            early[k].append(line)
    epoch = time.monotonic_ns() + EPOCH_MARGIN_NS
    for child in children:
        assert child.stdin is not None
        try:
            child.stdin.write(f"{epoch}\n")
            child.stdin.flush()
        except BrokenPipeError:  # it failed before the rendezvous: its stderr says why
            pass
    worst = 0
    docs = []
    for k, (name, child) in enumerate(zip(names, children, strict=True)):
        out, err = child.communicate()
        sys.stderr.write("".join(early[k]) + err)
        worst = max(worst, child.returncode)
        if args.format == "json":
            try:
                result = json.loads(out)
            except ValueError:
                result = None
            docs.append({"processor": name, "exit_status": child.returncode,
                         "result": result})
        else:
            sys.stdout.write(f"== processor {name} (exit {child.returncode})\n{out}")
    if args.format == "json":
        sys.stdout.write(json.dumps({"schema": "metah-run-zenoh/1", "processors": docs},
                                    indent=2) + "\n")
    return worst
