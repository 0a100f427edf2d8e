"""The corpus mission table: every shared mission MissionLab compiles, translated with the
Pioneer profile and driven in a world of its folder by the virtual-time executor, until
its final FSA state (or halt) or a virtual time limit. Prints the table of
``docs/robot.md`` ("Missions run in their worlds") and the simulator's speed.

    .venv/bin/python bench/bench_missions.py [--limit-s 600] [--markdown]

The world of a mission is the first overlay of its own overlay folder that has a
``StartPlace`` (else the first non-empty one, else ``Empty.ovl``); ``WORLDS`` overrides
it where the mission names its world in its comments or was written for another.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.diagnostics import Diagnostics
from metah_py.sim import build_simulator, load_world
from metah_py.sim.device import RobotDevice
from metah_py.sim.lockstep import ExecutorError, VirtualExecutor
from metah_py.sim.missions import corpus_missions, pick_world
from metah_py.translate import cnl
from metah_py.translate.cli import load_networks, translate_all
from metah_py.translate.emit import Options
from metah_py.translate.profile import load_profile

ROOT = Path(__file__).resolve().parent.parent
S = 1_000_000_000


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mlab", type=Path, default=ROOT.parent / "shared" / "mlab")
    ap.add_argument("--limit-s", type=float, default=600.0, help="virtual seconds per mission")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--only", help="substring of the missions to run")
    ap.add_argument("--progress", action="store_true", help="one line per mission on stderr")
    args = ap.parse_args(argv)
    d = Diagnostics()
    prof = load_profile(ROOT / "models" / "profiles" / "pioneer.toml", d)
    assert prof is not None
    lib = args.mlab / "library"
    index = cnl.library_index(lib, d)
    rows = []
    steps_total = 0
    wall_total = 0.0
    for rel in corpus_missions(args.mlab):
        if args.only and args.only not in rel:
            continue
        dd = Diagnostics()
        nets = load_networks(args.mlab / "cdl" / rel, lib, dd)
        trs = translate_all(nets, prof, index, Options(), dd) if nets else []
        if not trs:
            rows.append((rel, "-", "-", "translate failed", "", 0, 0.0, 0, 0.0))
            continue
        tr = trs[0]
        world = pick_world(args.mlab, rel)
        got = load_world(world, None, dd)
        assert got is not None, [x.render() for x in dd.errors]
        sim = build_simulator(*got, dd)
        assert sim is not None
        clock = [0]
        dev = RobotDevice(sim, lambda c=clock: c[0])
        try:
            ex = VirtualExecutor(tr.system, tr.node_config, {"robot": dev}, clock=clock)
        except ExecutorError as exc:
            rows.append((rel, str(world.relative_to(args.mlab / "overlays")), "-",
                         f"not run: {exc}"[:90], "", 0, 0.0, 0, 0.0))
            continue
        t0 = time.perf_counter()
        try:
            res = ex.run(int(args.limit_s * S), stop=dev.finished)
            status = ("final" if dev.final_state is not None else
                      "halted" if dev.halted is not None else "time limit")
        except ExecutorError as exc:
            status = f"failed: {exc}"[:90]
            res = None
        wall = time.perf_counter() - t0
        steps = sim.steps
        steps_total += steps
        wall_total += wall
        r = dev.results()
        rows.append((rel, str(world.relative_to(args.mlab / "overlays")),
                     " > ".join(r["states_visited"]), status,
                     str(res.misses if res is not None else "-"), r["collisions"],
                     sim.t_ns / S, steps, wall))
        if args.progress:
            print(f"# {rel}: {status} at {sim.t_ns / S:.1f} s ({wall:.1f} s wall)",
                  file=sys.stderr, flush=True)
    ok = sum(1 for r in rows if r[3] in ("final", "halted"))
    if args.markdown:
        print("| mission | world | states visited | end | misses | collisions | time (s) |")
        print("|---|---|---|---|---:|---:|---:|")
        for rel, world, states, status, misses, coll, t, _, _ in rows:
            print(f"| `{rel}` | `{world}` | {states} | {status} | {misses} | {coll} | "
                  f"{t:.1f} |")
    else:
        for rel, world, states, status, misses, coll, t, _steps, wall in rows:
            print(f"{rel:60} {world:45} {status:12} misses {misses:>3} coll {coll:>2} "
                  f"t {t:7.1f} s  wall {wall:6.2f} s  {states[:80]}")
    print(f"{ok}/{len(rows)} missions reached their final state or halted")
    if wall_total:
        print(f"simulator: {steps_total} physics steps in {wall_total:.1f} s of executor "
              f"wall time (mission nodes included): {steps_total / wall_total:,.0f} steps/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
