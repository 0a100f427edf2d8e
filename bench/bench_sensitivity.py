"""Fixed-priority wcet sensitivity at scale (issue 15: "sensitivity computed within a few
times the analysis").

For generated single-processor models (the ones of ``bench_commands.py``: periods
log-uniform in 1 ms .. 1 s, UUniFast utilizations, rate monotonic) prints CPU seconds
of, in the same run:

* the analysis without sensitivity (``analyse_system``, the reference the issue names),
* ``fp_sensitivity`` as shipped (slack tables, vectorised bounds, jumping bisection),
* ``fp_sensitivity(method="bisect")``, the earlier plain binary search (the baseline),

and checks that both give the same results.

    .venv/bin/python bench/bench_sensitivity.py [--sizes 1000,5000] [--u 0.7] [--no-baseline]
    .venv/bin/python bench/bench_sensitivity.py --quick      (200 processes, seconds)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from bench_commands import generate  # noqa: E402

from metah_py.analysis.sensitivity import fp_sensitivity  # noqa: E402
from metah_py.analysis.system import (  # noqa: E402
    DEFAULT_MODE,
    AnalysisConfig,
    analyse_system,
    mode_tasksets,
)
from metah_py.diagnostics import Diagnostics  # noqa: E402
from metah_py.lang import load_file  # noqa: E402


def cpu(fn: Callable[..., object], *args: object, **kw: object) -> tuple[float, object]:
    t0 = time.process_time()
    out = fn(*args, **kw)
    return time.process_time() - t0, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,5000")
    ap.add_argument("--u", type=float, default=0.7)
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the plain bisection (minutes at 5,000 processes)")
    ap.add_argument("--quick", action="store_true", help="200 processes only")
    args = ap.parse_args(argv)
    sizes = [200] if args.quick else [int(x) for x in args.sizes.split(",") if x]
    print(f"{'processes':>9} {'analysis':>9} {'sens.':>8} {'bisect':>8} {'sens/analysis':>14}"
          " same")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"p{n}.mh"
            path.write_text(generate(n, args.u), encoding="utf-8")
            system = load_file(path, Diagnostics())
            assert system is not None
            app = system.applications[0]
            ts = next(iter(mode_tasksets(system, app, DEFAULT_MODE).values()))[0]
            t_an, _ = cpu(analyse_system, system, AnalysisConfig(sensitivity=False))
            t_fast, fast = cpu(fp_sensitivity, ts)
            same = "-"
            t_base = float("nan")
            if not args.no_baseline:
                t_base, base = cpu(fp_sensitivity, ts, method="bisect")
                same = "yes" if base == fast else "NO"
            print(f"{n:9} {t_an:8.2f}s {t_fast:7.2f}s {t_base:7.2f}s {t_fast / t_an:14.2f} "
                  f"{same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
