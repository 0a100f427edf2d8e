"""Benchmark of the 2-D robot simulator, headless: physics steps per second and sonar
sweeps per second in MissionLab worlds of different sizes, with the grid index (cached
answers per cell block) against the same grid walked on every query and a naive scan of
every shape (the baselines), and with and without the visibility tracking
that the reaction-time check uses. Prints its figures.

    .venv/bin/python bench/bench_robot_sim.py [--seconds 60]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.diagnostics import Diagnostics
from metah_py.sim import build_simulator, load_world
from metah_py.sim.geometry import GridIndex

ROOT = Path(__file__).resolve().parent.parent
WORLDS = ("demos/usability_demos-1997/Task0/World_A.ovl", "demos/honda_demos/marc3f.ovl",
          "demos/usability_demos-2000/airport.ovl")
S = 1_000_000_000


class NaiveIndex(GridIndex):
    """Every shape is a candidate (what the grid index avoids)."""

    def near(self, x: float, y: float, radius: float) -> list:  # type: ignore[type-arg]
        return list(self.shapes)


def drive(world: Path, seconds: float, visibility: bool, index: str) -> tuple[float, float]:
    d = Diagnostics()
    got = load_world(world, None, d)
    assert got is not None
    sim = build_simulator(*got, d, track_visibility=visibility)
    assert sim is not None
    if index == "walk":  # the grid without its per-block cache of answers
        sim.index.cache = sim.object_index.cache = None
    if index == "naive":
        shapes = [s for s in sim.shapes if sim.shape_kind[s.ident] != "item"]
        idx = NaiveIndex(shapes)
        sim.index = idx
    t0 = time.perf_counter()
    t = 0
    k = 0
    sweeps = 0
    while t < seconds * S:
        t += 100_000_000  # a 10 Hz control loop: sweep, then a command
        sim.sonar(t)
        sweeps += 1
        k += 1
        sim.command(t, 0.4 * math.cos(k / 20), 0.4 * math.sin(k / 20))
    dt = time.perf_counter() - t0
    return sim.steps / dt, sweeps / dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mlab", type=Path, default=ROOT.parent / "shared" / "mlab")
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    args = ap.parse_args(argv)
    print(f"{'world':45} {'shapes':>6} {'index':>6} {'visib.':>6} {'steps/s':>10} "
          f"{'sweeps/s':>9}")
    for rel in WORLDS:
        world = args.mlab / "overlays" / rel
        d = Diagnostics()
        got = load_world(world, None, d)
        assert got is not None
        sim = build_simulator(*got, d)
        assert sim is not None
        n = len(sim.shapes)
        for index in ("grid", "walk", "naive"):
            for vis in (False, True):
                steps, sweeps = drive(world, args.seconds, vis, index)
                print(f"{rel:45} {n:>6} {index:>6} "
                      f"{'yes' if vis else 'no':>6} {steps:10,.0f} {sweeps:9,.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
