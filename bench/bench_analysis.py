"""Benchmark of the exact analyses on random task sets; prints its figures.

Task sets: UUniFast utilizations (Bini & Buttazzo 2005) for U = 0.7 and 0.9, periods
log-uniform in [10 ms, 1 s], integer ns, implicit deadlines, rate monotonic.  Reported:
wall time of the full response-time analysis, the exact breakdown factor (FP and EDF),
and the exact wcet sensitivity of every task.

Targets: 1000 tasks RTA <= 0.1 s, breakdown <= 1 s.

    .venv/bin/python bench/bench_analysis.py [--seed N] [--sets K]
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


def random_taskset(n: int, u: float, seed: int, policy: Policy = Policy.RATE_MONOTONIC
                   ) -> TaskSet:
    rng = random.Random(seed)
    tasks = []
    lo, hi = math.log(10e6), math.log(1e9)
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
    args = ap.parse_args(argv)
    print(f"{'n':>5} {'U':>4} {'sched':>6} {'RTA s':>8} {'bd FP s':>8} {'alpha':>8} "
          f"{'bd EDF s':>8} {'sens s':>8} {'sens/task ms':>12}")
    worst_rta = worst_bd = 0.0
    for n in (10, 100, 1000):
        for u in (0.7, 0.9):
            for k in range(args.sets):
                ts = random_taskset(n, u, args.seed * 1000 + k)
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
                print(f"{n:>5} {u:>4} {rta.schedulable!s:>6} {t_rta:8.4f} {t_bd:8.4f} "
                      f"{alpha:>8} {t_edf:8.4f} {label} {per:12.2f}")
    if args.sens_sample:
        print(f"* sensitivity of the first {args.sens_sample} tasks only")
    print(f"1000 tasks: worst RTA {worst_rta:.4f} s (target 0.1), "
          f"worst breakdown {worst_bd:.4f} s (target 1.0)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
