"""Benchmark of the offset analyses; prints its figures.

Random task sets with offsets: ``n`` processes in ``g`` period groups (periods drawn from
a set whose hyperperiod grows with ``g``), offsets uniform in the period, utilization 0.7,
rate monotonic, integer ns. Per set: wall time of the exact offset-pattern simulation
(:func:`metah_py.analysis.offsets.offset_responses`; the baseline, where it is
affordable), of the offset transactions (:func:`metah_py.analysis.transactions.
transaction_responses`) and of the synchronous RTA, and how much tighter than synchronous
the transaction bounds are (sum over processes) and how far above the exact responses.

    .venv/bin/python bench/bench_offsets.py [--quick] [--seed N] [--sets K]
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.analysis import Policy, Task, TaskSet, response_times
from metah_py.analysis.offsets import OffsetMethod, offset_responses
from metah_py.analysis.transactions import transaction_responses

MS = 1_000_000
BASE = (10, 12, 15, 20, 25, 40, 50, 60, 100, 120, 150, 200)


def taskset(n: int, groups: int, rng: random.Random) -> TaskSet:
    periods = rng.sample(BASE, groups)
    shares = [rng.random() for _ in range(n)]
    total = sum(shares)
    tasks = []
    for i in range(n):
        t = periods[i % groups] * MS
        c = max(1, int(0.7 * shares[i] / total * t))
        tasks.append(Task(f"t{i}", t, t, c, offset_ns=rng.randrange(0, t)))
    return TaskSet(tuple(tasks), Policy.RATE_MONOTONIC)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small sizes (CI, shared machine)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sets", type=int, default=5)
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    sizes = [(6, 2), (8, 3)] if args.quick else [(6, 2), (10, 3), (20, 4), (40, 6), (80, 8)]
    sets = 2 if args.quick else args.sets
    print(f"{'n':>4} {'groups':>6} {'exact s':>9} {'trans s':>9} {'rta s':>9} "
          f"{'tighter':>8} {'above exact':>11}")
    for n, g in sizes:
        te = tt = tr = 0.0
        tighter = above = 0
        exact_sets = 0
        for _ in range(sets):
            ts = taskset(n, g, rng)
            t0 = time.perf_counter()
            ex = offset_responses(ts)
            t1 = time.perf_counter()
            tb = transaction_responses(ts)
            t2 = time.perf_counter()
            sync = response_times(ts)
            t3 = time.perf_counter()
            te, tt, tr = te + t1 - t0, tt + t2 - t1, tr + t3 - t2
            for b, s in zip(tb, sync.responses, strict=True):
                if b.response_ns is not None and s.response_ns is not None:
                    tighter += s.response_ns - b.response_ns
            if ex.method is OffsetMethod.EXACT_SIMULATION:
                exact_sets += 1
                for b, (_, r, _) in zip(tb, ex.responses, strict=True):
                    if b.response_ns is not None:
                        above += b.response_ns - r
        print(f"{n:>4} {g:>6} {te / sets:>9.4f} {tt / sets:>9.4f} {tr / sets:>9.4f} "
              f"{tighter / sets / MS:>6.1f}ms {above / max(1, exact_sets) / MS:>9.1f}ms"
              f"  ({exact_sets}/{sets} simulated exactly)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
