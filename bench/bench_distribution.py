"""Benchmark of the multiprocessor analyses; prints its figures.

1. Whole-system analysis with buses: 10 processors x 100 processes (1000 processes), a
   chain of delayed connections crossing processors over two buses (one CAN-like
   fixed-priority, one FIFO), jittered processes; compared in the same run with the same
   model without buses (the per-processor analysis alone: the peer baseline).
2. Allocation: on small random systems, first-fit decreasing and the optimal branch and
   bound against the exhaustive enumeration of every assignment (the naive baseline):
   time and quality (processors used vs the optimum).

    .venv/bin/python bench/bench_distribution.py [--seed N]
"""

from __future__ import annotations

import argparse
import itertools
import random
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.analysis.allocate import allocate, bind
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.analysis.verdict import combine, mode_verdict
from metah_py.model import (
    Application,
    Binding,
    Bus,
    BusPolicy,
    Connection,
    ExecTime,
    Port,
    PortDirection,
    PortKind,
    Process,
    Processor,
    System,
    TypeDef,
)

MS = 1_000_000
CFG = AnalysisConfig(sensitivity=False, advice=False, breakdown=False)


def big_system(n_cpu: int, per_cpu: int, seed: int) -> System:
    rng = random.Random(seed)
    cpus = tuple(Processor(f"c{i}") for i in range(n_cpu))
    buses = (Bus("can", 1_000_000, 20_000, BusPolicy.FIXED_PRIORITY, 71),
             Bus("eth", 100_000_000, 50_000, BusPolicy.FIFO, 304))
    procs, conns, binds = [], [], []
    n = n_cpu * per_cpu
    for i in range(n):
        period = rng.choice([10, 20, 40, 50, 100, 200]) * MS
        c = max(1, int(period * rng.uniform(0.2, 0.7) / per_cpu))
        ports = (Port("i", PortDirection.IN, PortKind.DATA, "T"),
                 Port("o", PortDirection.OUT, PortKind.DATA, "T", message_size=8))
        procs.append(Process(f"p{i}", ports, period, execution_time=ExecTime(c),
                             jitter_ns=rng.choice([0, 0, 100_000])))
    for k in range(n_cpu):
        binds.append(Binding(f"c{k}", tuple(f"p{i}" for i in range(k, n, n_cpu))))
    for i in range(n - 1):
        bus = None
        if i % n_cpu != (i + 1) % n_cpu and i % 10 == 0:  # 10 % of the links cross a bus
            bus = "can" if i % 20 == 0 else "eth"
        conns.append(Connection(f"p{i}", "o", f"p{i + 1}", "i", bus=bus))
    app = Application("app", tuple(p.name for p in procs), tuple(conns), tuple(binds),
                      clock_skew_ns=50_000)
    return System((TypeDef("T"),), cpus, tuple(procs), (app,), buses=buses)


def timed(fn, *args, **kw):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0


def bench_system(seed: int) -> None:
    s = big_system(10, 100, seed)
    no_bus = replace(s, applications=(replace(
        s.applications[0], clock_skew_ns=0,
        connections=tuple(replace(c, bus=None) for c in s.applications[0].connections)),))
    analyse_system(no_bus, CFG)  # warm up (imports, caches)
    _, t_base = timed(analyse_system, no_bus, CFG)
    rep, t_bus = timed(analyse_system, s, CFG)
    mode = rep.applications[0].modes[0]
    msgs = sum(len(b.messages) for b in mode.buses)
    print(f"system analysis, 10 processors x 100 processes, {msgs} bus streams: "
          f"{t_bus:.2f} s with buses vs {t_base:.2f} s without (baseline); "
          f"buses feasible: {[b.feasible for b in mode.buses]}")


def small_system(rng: random.Random, n: int, n_cpu: int) -> System:
    cpus = tuple(Processor(f"c{i}") for i in range(n_cpu))
    procs = []
    for i in range(n):
        t = rng.choice([4, 6, 8, 12, 24]) * MS
        procs.append(Process(f"p{i}", period_ns=t,
                             execution_time=ExecTime(int(t * rng.uniform(0.15, 0.75)))))
    app = Application("app", tuple(p.name for p in procs))
    return System(processors=cpus, processes=tuple(procs), applications=(app,))


def brute(s: System) -> int | None:
    app = s.applications[0]
    best = None
    for combo in itertools.product([c.name for c in s.processors], repeat=len(app.processes)):
        placed = bind(s, app, dict(zip(app.processes, combo, strict=True)))
        rep = analyse_system(placed, CFG)
        if combine([mode_verdict("app", m) for m in rep.applications[0].modes]).ok:
            used = len(set(combo))
            best = used if best is None else min(best, used)
    return best


def bench_allocation(seed: int) -> None:
    rng = random.Random(seed)
    rows = []
    for _ in range(12):
        s = small_system(rng, rng.randint(5, 7), 4)
        h, th = timed(allocate, s)
        o, to = timed(allocate, s, optimal=True)
        b, tb = timed(brute, s)
        rows.append((h.processors_used, o.processors_used, b, th, to, tb))
    found = [r for r in rows if r[2] is not None]
    same = sum(1 for r in found if r[0] == r[2])
    opt_ok = all(r[1] == r[2] for r in found)
    print(f"allocation, {len(rows)} systems of 5-7 processes on 4 processors "
          f"({len(found)} allocatable): first-fit decreasing optimal on {same}/{len(found)}, "
          f"worst excess {max((r[0] or 99) - r[2] for r in found) if found else 0} "
          f"processor(s); branch and bound = enumeration on all: {opt_ok}")
    print(f"  mean time: first-fit {sum(r[3] for r in rows) / len(rows) * 1e3:.1f} ms, "
          f"branch and bound {sum(r[4] for r in rows) / len(rows) * 1e3:.1f} ms, "
          f"enumeration (baseline) {sum(r[5] for r in rows) / len(rows) * 1e3:.1f} ms")
    big = big_system(10, 10, seed)
    unbound = replace(big, applications=(replace(big.applications[0], bindings=(),
                                                 connections=()),))
    r, t = timed(allocate, unbound)
    print(f"allocation, 100 processes on 10 processors (first-fit decreasing): {t:.2f} s, "
          f"{r.status}, {r.processors_used} processors used")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    bench_system(args.seed)
    bench_allocation(args.seed)


if __name__ == "__main__":
    main()
