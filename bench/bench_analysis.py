"""Benchmark of the exact analyses on random task sets; prints its figures.

Task sets: UUniFast utilizations (Bini & Buttazzo 2005) for U in ``--utilizations``
(default 0.7, 0.9, 0.99, 0.9999), periods log-uniform in ``[1 s / R, 1 s]`` for every
period ratio ``R`` of ``--ratios`` (default 10^2, 10^4, 10^6: a ratio of 100 never reaches
the reduced scheduling-point set, used above 1,000,000 plain points, nor the vectorised
level sums), integer ns, implicit deadlines, rate monotonic.  Reported: time of the full
response-time analysis, the exact breakdown factor (FP and EDF), and the exact wcet
sensitivity of every task.

Targets: 1000 tasks RTA <= 0.1 s, breakdown <= 1 s.

    .venv/bin/python bench/bench_analysis.py [--seed N] [--sets K] [--sizes 10,100,1000]
        [--ratios 1e2,1e4,1e6] [--utilizations 0.7,0.9,0.99,0.9999]
    .venv/bin/python bench/bench_analysis.py --quick     (10 and 100 tasks, one set each)
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.analysis import (
    Policy,
    Task,
    TaskSet,
    edf_breakdown,
    fp_breakdown,
    fp_sensitivity,
    response_times,
)


def uunifast(n: int, u: float, rng: random.Random) -> list[float]:
    """Bini & Buttazzo (2005), "Measuring the performance of schedulability tests"."""
    out: list[float] = []
    s = u
    for i in range(1, n):
        nxt = s * rng.random() ** (1.0 / (n - i))
        out.append(s - nxt)
        s = nxt
    out.append(s)
    return out


def random_taskset(n: int, u: float, seed: int, policy: Policy = Policy.RATE_MONOTONIC,
                   ratio: float = 100.0) -> TaskSet:
    rng = random.Random(seed)
    tasks = []
    lo, hi = math.log(1e9 / ratio), math.log(1e9)
    for i, ui in enumerate(uunifast(n, u, rng)):
        period = int(math.exp(rng.uniform(lo, hi)))
        wcet = max(1, int(ui * period))
        tasks.append(Task(f"t{i}", period, period, wcet))
    return TaskSet(tuple(tasks), policy)


def timed(fn, *args, **kw):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    r = fn(*args, **kw)
    return r, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sets", type=int, default=3, help="task sets per (n, U)")
    ap.add_argument("--sens-sample", type=int, default=0,
                    help="for n = 1000 time the sensitivity of this many tasks only (0: all)")
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--ratios", default="1e2,1e4,1e6", help="period ratios max/min")
    ap.add_argument("--utilizations", default="0.7,0.9,0.99,0.9999")
    ap.add_argument("--quick", action="store_true", help="10 and 100 tasks, one set each")
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",") if x]
    if args.quick:
        sizes, args.sets = [10, 100], 1
    ratios = [float(x) for x in args.ratios.split(",") if x]
    utils = [float(x) for x in args.utilizations.split(",") if x]
    print(f"{'n':>5} {'ratio':>6} {'U':>6} {'sched':>6} {'RTA s':>8} {'bd FP s':>8} "
          f"{'alpha':>8} {'bd EDF s':>8} {'sens s':>8} {'sens/task ms':>12}")
    worst_rta = worst_bd = 0.0
    for n, ratio, u in ((n, r, u) for n in sizes for r in ratios for u in utils):
        for k in range(args.sets):
            ts = random_taskset(n, u, args.seed * 1000 + k, ratio=ratio)
            rta, t_rta = timed(response_times, ts)
            bd, t_bd = timed(fp_breakdown, ts)
            _, t_edf = timed(edf_breakdown, ts.with_policy(Policy.EDF))
            names = None
            if n >= 1000 and args.sens_sample:
                names = [t.name for t in ts.tasks[: args.sens_sample]]
            sens, t_sens = timed(fp_sensitivity, ts, None, names)
            per = t_sens / len(sens) * 1e3
            if n == 1000:
                worst_rta = max(worst_rta, t_rta)
                worst_bd = max(worst_bd, t_bd)
            alpha = "-" if bd.scaling_factor is None else f"{float(bd.scaling_factor):.4f}"
            label = f"{t_sens:8.3f}" + ("*" if names else " ")
            print(f"{n:>5} {ratio:6.0e} {u:>6} {rta.schedulable!s:>6} {t_rta:8.4f} "
                  f"{t_bd:8.4f} {alpha:>8} {t_edf:8.4f} {label} {per:12.2f}")
    if args.sens_sample:
        print(f"* sensitivity of the first {args.sens_sample} tasks only")
    print(f"1000 tasks: worst RTA {worst_rta:.4f} s (target 0.1), "
          f"worst breakdown {worst_bd:.4f} s (target 1.0)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
