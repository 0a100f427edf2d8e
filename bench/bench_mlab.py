"""Benchmark the CDL front end on the MissionLab corpus.

Prints the library load time (cold: textX parse into an empty cache folder; warm:
from the pickled cache), then the expansion time of every mission (warm library) and
the total. Targets (docs/mlab-cdl.md): the largest mission <= 1 s, the whole corpus
<= 30 s.

    .venv/bin/python bench/bench_mlab.py [--mlab DIR] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from metah_py.diagnostics import Diagnostics  # noqa: E402
from metah_py.translate.cdl import expand_mission, library  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mlab", type=Path,
                    default=Path(os.environ.get("METAH_MLAB_DIR", REPO / ".." / "shared" / "mlab")))
    ap.add_argument("--repeat", type=int, default=1, help="expansions per mission (best kept)")
    args = ap.parse_args(argv)
    lib = args.mlab / "library"
    missions = sorted((args.mlab / "cdl").rglob("*.cdl"))
    if not lib.is_dir() or not missions:
        print(f"no corpus at {args.mlab}", file=sys.stderr)
        return 2

    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("XDG_CACHE_HOME")
        os.environ["XDG_CACHE_HOME"] = tmp
        library._memory.clear()
        t0 = time.perf_counter()
        library.load_library(lib, Diagnostics())
        cold = time.perf_counter() - t0
        library._memory.clear()
        t0 = time.perf_counter()
        library.load_library(lib, Diagnostics())
        disk = time.perf_counter() - t0
        if old is None:
            del os.environ["XDG_CACHE_HOME"]
        else:
            os.environ["XDG_CACHE_HOME"] = old
    print(f"library load, cold (textX parse + load): {cold:7.3f} s")
    print(f"library load, from the disk cache:       {disk:7.3f} s")

    total = 0.0
    worst = (0.0, "")
    t_all = time.perf_counter()
    for m in missions:
        best = float("inf")
        nets: list[object] = []
        d = Diagnostics()
        for _ in range(max(1, args.repeat)):
            d = Diagnostics()
            t0 = time.perf_counter()
            nets = list(expand_mission(m, lib, d))
            best = min(best, time.perf_counter() - t0)
        total += best
        rel = m.relative_to(args.mlab / "cdl")
        worst = max(worst, (best, str(rel)))
        status = f"{len(nets)} network(s)" if not d.has_errors else f"{len(d.errors)} error(s)"
        print(f"{best:7.3f} s  {rel}  {status}")
    wall = time.perf_counter() - t_all
    print(f"total: {total:.2f} s for {len(missions)} missions (wall {wall:.2f} s; "
          "library from the in-memory cache)")
    print(f"slowest mission: {worst[0]:.3f} s  {worst[1]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
