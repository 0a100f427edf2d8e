"""Benchmark of the event-driven simulator: simulated jobs per second; prints its figures.

Random implicit-deadline task sets (UUniFast, U = 0.7 / 0.9, periods log-uniform in
[10 ms, 1 s], integer ns), fixed horizon, RM and EDF, with and without recording slices.
Target: >= 100,000 simulated jobs/s for 10, 100 and 1000 tasks.

    .venv/bin/python bench/bench_sim.py [--horizon-s 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_analysis import random_taskset

from metah_py.analysis import Policy, simulate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--horizon-s", type=float, default=None,
                    help="simulated seconds (default: scaled so each run has ~200k jobs)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    print(f"{'n':>5} {'U':>4} {'policy':>6} {'record':>6} {'jobs':>9} {'slices':>9} "
          f"{'s':>7} {'jobs/s':>10}")
    worst = float("inf")
    for n in (10, 100, 1000):
        for u in (0.7, 0.9):
            base = random_taskset(n, u, args.seed)
            rate = sum(1e9 / t.period_ns for t in base.tasks)  # jobs per simulated second
            horizon_s = args.horizon_s if args.horizon_s else 200_000 / rate
            horizon = int(horizon_s * 1e9)
            for policy in (Policy.RATE_MONOTONIC, Policy.EDF):
                ts = base.with_policy(policy)
                for record in (False, True):
                    t0 = time.perf_counter()
                    res = simulate(ts, horizon, drain_ns=0, record=record)
                    dt = time.perf_counter() - t0
                    jps = res.jobs_simulated / dt
                    worst = min(worst, jps)
                    print(f"{n:>5} {u:>4} {policy.short:>6} {record!s:>6} "
                          f"{res.jobs_simulated:>9} {len(res.slices):>9} {dt:7.3f} "
                          f"{jps:10.0f}")
    print(f"worst: {worst:,.0f} simulated jobs/s (target 100,000)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
