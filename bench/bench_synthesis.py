"""Synthesis: time to the optimum with 10, 30 and 100 free periods, three ways.

* ``cegar``: ``metah synthesize``'s engine (counterexample-guided: Z3 proposes, the exact
  analysis refutes with proved unschedulability cores);
* ``direct``: the direct exact encoding of fixed-priority schedulability (Zeng & Di
  Natale's scheduling points over every possible period, one Z3 optimisation);
* ``descent``: the sensitivity-guided heuristic alone (verified, not proved optimal).

Random rate-monotonic models (seeded): each process picks 4 periods from a pool of
non-harmonic values (10 ms .. 200 ms) and a cost that loads one processor 60-160 % at
the shortest periods, so schedulability decides; objective ``max-rate``. Every answer is
checked by the same exact oracle; "gap" is the heuristic's sum of periods over the
optimum (``~`` before it: over the best the engine found without proving it). Usage::

    .venv/bin/python bench/bench_synthesis.py [--sizes 10,30,100] [--seeds 3] [--timeout 120]
                                              [--work N]

``--work N`` bounds each engine by counted work instead of (as well as) the clock: the
statuses are then the same on any machine and load.

Seconds vary with the machine's load; run it on a quiet machine to compare. The work
columns (millions of units: Z3's resource counter plus the analysis' charge,
``metah_py.synth.budget``) do not: they compare engines on a loaded machine too.
"""

from __future__ import annotations

import argparse
import random
import time
from fractions import Fraction

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.synth.budget import Budget
from metah_py.synth.direct import direct_max_rate
from metah_py.synth.encode import Encoding
from metah_py.synth.heuristic import descend
from metah_py.synth.oracle import Oracle
from metah_py.synth.problem import Problem
from metah_py.synth.synthesize import synthesize

POOL = [10, 12, 15, 18, 20, 25, 30, 35, 40, 50, 60, 75, 90, 100, 120, 150, 200]


def model(n: int, seed: int, cpus: int = 1) -> str:
    rnd = random.Random(seed)
    lines = []
    for k in range(cpus):
        lines += [f"processor cpu{k} is", "  scheduling => rate_monotonic;", f"end cpu{k};"]
    names = []
    per_cpu = max(1, n // cpus)
    for i in range(n):
        vals = sorted(rnd.sample(POOL, 4))
        share = rnd.uniform(0.6, 1.6) / per_cpu
        cost_us = max(10, round(share * vals[0] * 1000))
        lines += [f"process p{i} is", "attributes",
                  f"  period => one of ({', '.join(f'{v} ms' for v in vals)});",
                  f"  execution_time => {cost_us} us;", f"end p{i};"]
        names.append(f"p{i}")
    app = ["application app is", f"  processes {', '.join(names)};"]
    for k in range(cpus):
        on = [nm for i, nm in enumerate(names) if i % cpus == k]
        app.append(f"  on cpu{k} ({', '.join(on)});")
    app.append("end app;")
    return "\n".join(lines + app) + "\n"


def load(text: str) -> object:
    diags = Diagnostics()
    system = load_text(text, "<bench>", diags)
    assert system is not None and not diags.has_errors, diags.items
    return system


def _rlimit() -> int:
    import z3

    from metah_py.synth.budget import _count

    return _count(z3.Solver())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10,30,100")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--work", type=int, default=None,
                    help="counted work limit per engine (Z3 resource units)")
    ap.add_argument("--no-direct", action="store_true")
    args = ap.parse_args()
    print(f"{'n':>4} {'seed':>4} | {'cegar':>30} | {'direct':>35} | {'descent':>26}")
    print(f"{'':>4} {'':>4} | {'status':>8} {'s':>6} {'Mwork':>7} {'cuts':>6} | "
          f"{'status':>8} {'s':>6} {'Mwork':>7} {'points':>9} | {'s':>6} {'Mwork':>7} "
          f"{'gap':>10}")
    for n in (int(x) for x in args.sizes.split(",")):
        cpus = 1 if n <= 30 else 2
        for seed in range(args.seeds):
            system = load(model(n, seed, cpus))
            t0 = time.monotonic()
            r = synthesize(system, timeout_s=args.timeout, explain=False,  # type: ignore[arg-type]
                           work=args.work)
            t_c = time.monotonic() - t0
            opt = r.objectives[0].value if r.objectives else None
            d_txt = "-"
            if not args.no_direct:
                prob = Problem.build(system, "app")  # type: ignore[arg-type]
                w0 = _rlimit()
                d = direct_max_rate(prob, args.timeout, args.work)
                d_work = (_rlimit() - w0) / 1e6
                if d.status == "optimal" and d.assignment is not None:
                    enc = Encoding(prob)
                    chk = Oracle(prob, enc).check(None, d.assignment)
                    assert chk.ok, "the direct encoding proposed an infeasible assignment"
                    if r.status == "optimal":
                        assert Fraction(d.value or 0) == opt, (d.value, opt)
                d_txt = f"{d.status:>8} {d.seconds:6.2f} {d_work:7.1f} {d.points:9d}"
            prob = Problem.build(system, "app")  # type: ignore[arg-type]
            oracle = Oracle(prob, Encoding(prob))
            t0 = time.monotonic()
            hb = Budget(args.work, args.timeout)
            oracle.use(hb)
            h = descend(prob, oracle, {}, hb)
            t_h = time.monotonic() - t0
            gap = "-"
            if h is not None and opt:
                hv = sum(h.assignment.periods.values())
                mark = "" if r.status == "optimal" else "~"
                gap = f"{mark}{float(Fraction(hv) / opt - 1):+.2%}"
            elif h is None:
                gap = "none"
            print(f"{n:>4} {seed:>4} | {r.status:>8} {t_c:6.2f} {r.work / 1e6:7.1f} "
                  f"{r.cuts:6d} | {d_txt:>35} | {t_h:6.2f} {hb.used / 1e6:7.1f} {gap:>10}",
                  flush=True)


if __name__ == "__main__":
    main()
