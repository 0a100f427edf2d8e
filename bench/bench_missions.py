"""The corpus mission table of ``docs/robot.md`` ("Missions run in their worlds"): every
shared mission MissionLab compiles, translated with the Pioneer profile and driven by the
virtual-time executor in its worlds until it is complete (its final FSA state, a halt, or
for a cyclic mission its cycle completed: ``docs/robot.md``, "When a mission is
complete"), or a virtual time limit; a mission not complete in its first world is tried
in the other overlays of its folder (:func:`metah_py.sim.missions.run_mission`). Prints
the table and the simulator's speed with the mission's nodes running.

    .venv/bin/python bench/bench_missions.py [--limit-s 1800] [--other-limit-s 300]
                                             [--markdown] [--only TEXT]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.diagnostics import Diagnostics
from metah_py.sim.missions import COMPLETE, MissionRun, corpus_missions, run_mission
from metah_py.translate import cnl
from metah_py.translate.profile import load_profile

ROOT = Path(__file__).resolve().parent.parent
S = 1_000_000_000


def _ms(ns: int | None) -> str:
    return "-" if ns is None else f"{ns / 1e6:.0f} ms"


def _row(r: MissionRun) -> str:
    """The markdown table row of a mission's last run."""
    states = " > ".join(r.states) if len(r.states) <= 12 else (
        " > ".join(r.states[:11]) + f" > ... ({len(r.states)} states)")
    return (f"| `{r.mission}` | `{r.world}` | {r.end} | {states} | "
            f"{'-' if r.misses is None else r.misses} | {r.collisions} | "
            f"{r.time_ns / S:.1f} | {_ms(r.reaction_max_ns)} / {_ms(r.reaction_bound_ns)} |")


def _shown(runs: list[MissionRun]) -> MissionRun:
    """The run a mission's table row shows: the world it completed in, else its own
    (first) world, the one with the long limit."""
    return runs[-1] if runs[-1].end in COMPLETE else runs[0]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mlab", type=Path, default=ROOT.parent / "shared" / "mlab")
    ap.add_argument("--limit-s", type=float, default=1800.0,
                    help="virtual seconds per mission and world")
    ap.add_argument("--other-limit-s", type=float, default=300.0,
                    help="virtual seconds in each further world of the mission's folder")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--only", help="substring of the missions to run")
    ap.add_argument("--reverse", action="store_true",
                    help="last mission first (two runs from both ends share the work)")
    args = ap.parse_args(argv)
    d = Diagnostics()
    prof = load_profile(ROOT / "models" / "profiles" / "pioneer.toml", d)
    assert prof is not None
    index = cnl.library_index(args.mlab / "library", d)
    runs = []
    missions = corpus_missions(args.mlab)
    for rel in reversed(missions) if args.reverse else missions:
        if args.only and args.only not in rel:
            continue
        got = run_mission(args.mlab, rel, prof, index, int(args.limit_s * S),
                          other_limit_ns=int(args.other_limit_s * S))
        runs.append(got)
        print(f"# {_row(_shown(got))} ({sum(r.wall_s for r in got):.1f} s wall, {len(got)} "
              "world(s))", file=sys.stderr, flush=True)
    done = sum(1 for g in runs if g[-1].end in COMPLETE)
    if args.markdown:
        print("| mission | world | end | states visited | misses | collisions | time (s) "
              "| reaction max / bound |")
        print("|---|---|---|---|---:|---:|---:|---|")
        for g in runs:
            print(_row(_shown(g)))
    else:
        for g in runs:
            for r in g:
                print(f"{r.mission:62} {r.world:55} {r.end[:40]:40} misses "
                      f"{'-' if r.misses is None else r.misses:>3} coll {r.collisions:>2} "
                      f"t {r.time_ns / S:7.1f} s wall {r.wall_s:6.1f} s")
    print(f"\n{done}/{len(runs)} missions complete (final state, halted, or cycle "
          "completed)")
    steps = sum(r.steps for g in runs for r in g)
    wall = sum(r.wall_s for g in runs for r in g)
    if wall:
        print(f"simulator with the missions' nodes: {steps} physics steps in {wall:.1f} s of "
              f"executor wall time = {steps / wall:,.0f} steps/s "
              f"({steps * 0.005 / wall:,.0f} x real time at the 5 ms step)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
