"""End-to-end command timings on big models (issue 15: "make the path a user takes as
fast as the core").

Generates single-processor models of N processes without connections (periods
log-uniform in 1 ms .. 1 s, UUniFast utilizations for U = 0.7, rate monotonic) and
the 79-mode translated MissionLab robot when the corpus is there, then times in fresh
interpreters: ``metah check`` (the baseline: parse + validate), ``metah analyze
--no-sensitivity``, ``metah analyze`` (the default: sensitivity only on processors of at
most 300 processes), ``metah analyze --sensitivity`` (forced) and, in process, the
analysis core alone (``analyse_system``). Prints best wall and CPU seconds of
``--repeat`` runs and the analyze/check ratio (target <= 2).

The commands run with ``METAH_NO_CACHE=1`` (every run parses its model, as when these
figures were first taken): with the parse cache, the second ``check`` of an unchanged
file only loads it (~0.15 s at 5,000 processes instead of ~2.6 s), which would turn the
ratio into a comparison of a cache hit with an analysis. ``--cache`` measures with the
caches on (the best of ``--repeat`` runs is then a warm run).

    .venv/bin/python bench/bench_commands.py [--sizes 1000,5000] [--repeat N] [--skip-sensitivity]
        [--robot ROBOT.mh]   (also times ``metah report`` of the robot and prints its size)
    .venv/bin/python bench/bench_commands.py --quick    (300 processes, seconds)
"""

from __future__ import annotations

import argparse
import math
import os
import random
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_analysis import uunifast  # noqa: E402  (one implementation for every bench)

ENTRY = "import sys; from metah_py.cli import main; sys.exit(main(sys.argv[1:]))"


def generate(n: int, u: float = 0.7, seed: int = 1) -> str:
    rng = random.Random(seed)
    lines = ["processor cpu is", "  scheduling => rate_monotonic;", "end cpu;"]
    for i, ui in enumerate(uunifast(n, u, rng)):
        period_us = int(math.exp(rng.uniform(math.log(1_000), math.log(1_000_000))))
        c_ns = max(1, int(ui * period_us * 1000))
        lines += [f"process p{i} is", "attributes", f"  period => {period_us} us;",
                  f"  execution_time => {c_ns} ns;", f"end p{i};"]
    lines += ["application big is",
              "  processes " + ", ".join(f"p{i}" for i in range(n)) + ";",
              "  on cpu;", "end big;"]
    return "\n".join(lines) + "\n"


CACHE_ENV = {"METAH_NO_CACHE": "1"}
"""The environment the commands run in (``--cache`` empties it)."""


def timed(argv: list[str], repeat: int) -> tuple[float, float, int]:
    best_wall = best_cpu = float("inf")
    rc = 0
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        rc = subprocess.run([sys.executable, "-c", ENTRY, *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL,
                            env=dict(os.environ, PYTHONPATH=str(REPO), **CACHE_ENV),
                            check=False).returncode
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    return best_wall, best_cpu, rc


def core(path: Path, sensitivity: bool) -> float:
    from metah_py.analysis.system import AnalysisConfig, analyse_system
    from metah_py.diagnostics import Diagnostics
    from metah_py.lang import load_file

    system = load_file(path, Diagnostics())
    assert system is not None
    t0 = time.perf_counter()
    analyse_system(system, AnalysisConfig(sensitivity=sensitivity))
    return time.perf_counter() - t0


def bench(label: str, path: Path, repeat: int, sensitivity: bool,
          report: bool = False) -> None:
    check = timed(["check", str(path)], repeat)
    rows = [("check", check)]
    rows.append(("analyze --no-sensitivity",
                 timed(["analyze", "--no-sensitivity", str(path)], repeat)))
    rows.append(("analyze (default)", timed(["analyze", str(path)], repeat)))
    if sensitivity:
        rows.append(("analyze --sensitivity", timed(["analyze", "--sensitivity", str(path)],
                                                    repeat)))
    out = path.with_suffix(".report.html")
    if report:
        rows.append(("report", timed(["report", str(path), "-o", str(out)], repeat)))
    print(f"\n{label}")
    print(f"  {'command':28} {'wall s':>8} {'cpu s':>8} {'cpu/check':>10} {'exit':>5}")
    for name, (wall, cpu, rc) in rows:
        print(f"  {name:28} {wall:8.2f} {cpu:8.2f} {cpu / check[1]:10.2f} {rc:5}")
    print(f"  {'core analyse_system, no sens.':28} {core(path, False):8.2f}")
    if report and out.exists():
        print(f"  report size: {out.stat().st_size / 1e6:.2f} MB (target <= 3 MB, <= 5 s)")
        out.unlink()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,5000")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--skip-sensitivity", action="store_true",
                    help="do not time analyze --sensitivity (minutes at 5,000)")
    ap.add_argument("--robot", type=Path, help="a translated robot .mh (e.g. the 79-mode one)")
    ap.add_argument("--quick", action="store_true", help="300 processes only")
    ap.add_argument("--cache", action="store_true",
                    help="run with the metamodel and parse caches on (default: off)")
    args = ap.parse_args(argv)
    if args.cache:
        CACHE_ENV.clear()
    if args.quick:
        args.sizes = "300"
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(x) for x in args.sizes.split(",") if x):
            path = Path(tmp) / f"p{n}.mh"
            path.write_text(generate(n), encoding="utf-8")
            bench(f"{n} processes, one processor, no connections (U = 0.7)", path,
                  args.repeat, not args.skip_sensitivity)
    if args.robot is not None:
        bench(f"translated robot {args.robot.name}", args.robot, args.repeat,
              not args.skip_sensitivity, report=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
