"""Benchmark of the mode-change transient analysis (``metah_py.analysis.transient``);
prints its figures, with the x-free union bound (every task of both modes released
together: the naive safe baseline) timed and compared on the same sets.

Sets: n tasks, UUniFast utilizations for the old and the new mode (each U = 0.6), periods
log-uniform in [10 ms, 1 s] (integer ns), implicit deadlines, rate monotonic; a third of
the tasks unchanged, a third old-only, a third new-only. Reported per size: wall time of
``minimal_offset`` (the bisection over the offset included), the offset and latency it
finds, and how many sets the union bound alone would declare infeasible at offset 0 while
the transient analysis proves them (the gain of analysing the request instant).

    .venv/bin/python bench/bench_modes.py [--seed N] [--sets K] [--quick]
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_analysis import uunifast  # one implementation for every bench

from metah_py.analysis.transient import (
    ChangeTask,
    Role,
    minimal_offset,
    transient,
)


def make(n: int, rng: random.Random) -> list[ChangeTask]:
    roles = [Role.UNCHANGED, Role.OLD, Role.NEW]
    role = [roles[k % 3] for k in range(n)]
    periods = [int(math.exp(rng.uniform(math.log(10e6), math.log(1e9)))) for _ in range(n)]
    old = [k for k in range(n) if role[k] is not Role.NEW]
    new = [k for k in range(n) if role[k] is not Role.OLD]
    cost = [0] * n
    for group in (old, new):
        for k, u in zip(group, uunifast(len(group), 0.6, rng), strict=True):
            cost[k] = max(cost[k], max(1, int(u * periods[k])))
    order = sorted(range(n), key=lambda k: (periods[k], k))
    rank = {k: r for r, k in enumerate(order)}
    return [ChangeTask(f"t{k}", f"t{k}", role[k], cost[k], periods[k], periods[k], rank[k])
            for k in range(n)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sets", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="small sizes, 3 sets")
    args = ap.parse_args()
    sizes = (6, 12) if args.quick else (6, 12, 24, 48)
    sets = 3 if args.quick else args.sets
    rng = random.Random(args.seed)
    print(f"{'tasks':>5} {'sets':>4} {'transient s/set':>15} {'union s/set':>11} "
          f"{'offset>0':>8} {'union-only fails':>16}")
    for n in sizes:
        t_tr = t_un = 0.0
        positive = gain = 0
        for _ in range(sets):
            ts = make(n, rng)
            t0 = time.perf_counter()
            tr, ok = minimal_offset(ts)
            t1 = time.perf_counter()
            union = transient(ts, 0, max_steps=0)  # budget 0: the union bound at once
            t2 = time.perf_counter()
            t_tr += t1 - t0
            t_un += t2 - t1
            positive += ok and tr.delta_ns > 0
            gain += transient(ts, 0).feasible and not union.feasible
        print(f"{n:>5} {sets:>4} {t_tr / sets:>15.4f} {t_un / sets:>11.4f} "
              f"{positive:>8} {gain:>16}")


if __name__ == "__main__":
    main()
