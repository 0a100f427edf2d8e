"""Start-up cost of the ``metah`` command (issue 15: ``--version``, ``check`` and ``fmt``
of a small model in <= 0.3 s).

Runs each command in a fresh interpreter ``--repeat`` times and prints the best wall
time and the best CPU time (user + system of the child: what load on a shared machine
disturbs least). Baselines in the same run: the bare interpreter (``python -c pass``,
the floor) and the eager parser the CLI used to build (every command module imported,
``build_parser()``), which is what every command paid before start-up was made lazy.

    .venv/bin/python bench/bench_startup.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MODEL = REPO / "models" / "figure8.mh"

CASES = [
    ("python -c pass (floor)", ["-c", "pass"]),
    ("eager parser: every command imported",
     ["-c", "from metah_py.cli import build_parser; build_parser()"]),
    ("metah --version", ["-c", "import sys; from metah_py.cli import main; "
                         "sys.exit(main(['--version']))"]),
    ("metah check figure8.mh", ["-c", "import sys; from metah_py.cli import main; "
                                f"sys.exit(main(['check', {str(MODEL)!r}]))"]),
    ("metah fmt figure8.mh", ["-c", "import sys; from metah_py.cli import main; "
                              f"sys.exit(main(['fmt', {str(MODEL)!r}]))"]),
    ("metah analyze figure8.mh", ["-c", "import sys; from metah_py.cli import main; "
                                  f"sys.exit(main(['analyze', {str(MODEL)!r}]))"]),
]


def measure(args: list[str], repeat: int) -> tuple[float, float]:
    best_wall = best_cpu = float("inf")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, env=env, check=False)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    return best_wall, best_cpu


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"{'command':42} {'best wall':>10} {'best cpu':>10}")
    for label, cmd in CASES:
        wall, cpu = measure(cmd, args.repeat)
        print(f"{label:42} {wall:9.3f}s {cpu:9.3f}s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
