"""Benchmark of the runtime (``metah run``); prints its figures with the load they were
taken under. Self-contained, about a minute.

1. Release lateness (time from a release instant to the runtime handling it) p50/p99/max
   at 100 Hz and 1 kHz, idle and with CPU load on the same core (two busy processes), for
   the runtime with each wait mechanism (``sleep`` = clock_nanosleep, the default;
   ``select`` = asyncio on a select loop, microsecond timeouts; ``epoll`` = asyncio's
   default loop; ``sleep`` + a 100 us final spin) and, in the same run, the naive loop
   ``while True: work(); await asyncio.sleep(period)``. Target: p99 <= 0.3 ms at 100 Hz
   under load where SCHED_FIFO is permitted, and >= 5x better than the naive loop.
2. Overrun containment: ``models/overrun_containment.mh`` (the slowest group's node runs
   3x its budget) for 10 s with process isolation: misses of the fastest group (target 0),
   beside one interpreter (which cannot contain it).
3. Runtime overhead per job (inputs resolved by stamp + outputs published + bookkeeping,
   CPU time) for a process with 3 data inputs and 2 outputs at 1 kHz, so that a model's
   ``dispatch_overhead`` can be set from a measurement.

    .venv/bin/python bench/bench_runtime.py [--quick]
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from metah_py.diagnostics import Diagnostics  # noqa: E402
from metah_py.lang import load_text  # noqa: E402
from metah_py.runtime import RunOptions, run  # noqa: E402
from metah_py.runtime.build import build_application  # noqa: E402
from metah_py.runtime.monitor import fmt_ns, quantile  # noqa: E402
from metah_py.runtime.spec import ApplicationSpec  # noqa: E402
from metah_py.validate import validate  # noqa: E402


def load() -> str:
    with open("/proc/loadavg", encoding="ascii") as f:
        return "load " + " ".join(f.read().split()[:3])


def spec(text: str) -> ApplicationSpec:
    diags = Diagnostics()
    system = load_text(text, "<bench>", diags)
    assert system is not None and not diags.has_errors
    assert not [d for d in validate(system) if d.severity.value == "error"]
    return build_application(system)


def one_process(period_us: int) -> ApplicationSpec:
    return spec(f"""processor cpu is end cpu;
process tick is attributes period => {period_us} us; execution_time => 50 us; end tick;
application a is processes tick; on cpu; end a;""")


def _hog(core: int) -> None:
    os.sched_setaffinity(0, {core})
    while True:
        pass


class Load:
    """Two busy SCHED_OTHER processes on ``core``."""

    def __init__(self, core: int, on: bool) -> None:
        self.core, self.on = core, on
        self.procs: list[multiprocessing.Process] = []

    def __enter__(self) -> Load:
        if self.on:
            ctx = multiprocessing.get_context("fork")
            for _ in range(2):
                p = ctx.Process(target=_hog, args=(self.core,), daemon=True)
                p.start()
                self.procs.append(p)
            time.sleep(0.2)
        return self

    def __exit__(self, *exc: object) -> None:
        for p in self.procs:
            p.terminate()
            p.join()


def naive(period_ns: int, duration_ns: int, core: int) -> list[int]:
    """``while True: work(); await asyncio.sleep(period)`` on asyncio's default loop;
    lateness against the grid the loop was meant to keep."""
    os.sched_setaffinity(0, {core})
    out: list[int] = []

    async def loop() -> None:
        t0 = time.monotonic_ns()
        k = 0
        while k * period_ns < duration_ns:
            out.append(time.monotonic_ns() - (t0 + k * period_ns))
            end = time.perf_counter_ns() + 50_000
            while time.perf_counter_ns() < end:
                pass
            await asyncio.sleep(period_ns / 1e9)
            k += 1

    asyncio.run(loop())
    return out


def lateness_row(label: str, values: list[int]) -> tuple[str, int | None]:
    v = sorted(values)
    p99 = quantile(v, 99)
    return (f"  {label:44s} n={len(v):5d}  p50 {fmt_ns(quantile(v, 50)):>8}  "
            f"p99 {fmt_ns(p99):>8}  max {fmt_ns(v[-1] if v else None):>8}", p99)


def lateness(quick: bool) -> None:
    print("1. Release lateness (one process, 50 us job; runtime: --isolation none, "
          "SCHED_FIFO where permitted, pinned)")
    allowed = sorted(os.sched_getaffinity(0))
    core = allowed[-1]
    for hz, seconds in ((100, 1.0 if quick else 2.0), (1000, 0.5 if quick else 1.0)):
        period = 1_000_000_000 // hz
        app = one_process(period // 1000)
        for loaded in (False, True):
            with Load(core, loaded):
                state = "under CPU load (2 busy processes on the core)" if loaded else "idle"
                print(f" {hz} Hz, {state} ({load()})")
                rows = []
                for label, wait, spin in (("runtime, wait=sleep (default)", "sleep", 0),
                                          ("runtime, wait=sleep + 100 us spin", "sleep", 100_000),
                                          ("runtime, wait=select (asyncio, us timeouts)",
                                           "select", 0),
                                          ("runtime, wait=epoll (asyncio default loop)",
                                           "epoll", 0)):
                    res = run(app, options=RunOptions(duration_ns=int(seconds * 1e9),
                                                      isolation="none", synthetic="worst",
                                                      wait=wait, spin_ns=spin))
                    line, p99 = lateness_row(label + (" [SCHED_OTHER]" if res.scheduling
                                                      != "SCHED_FIFO" else ""),
                                             [r.lateness_ns for r in res.records])
                    rows.append((label, p99))
                    print(line)
                line, naive_p99 = lateness_row("naive await asyncio.sleep(period) loop",
                                               naive(period, int(seconds * 1e9), core))
                print(line)
                best = rows[0][1]
                if best and naive_p99:
                    print(f"  -> default runtime p99 is {naive_p99 / best:.0f}x better than "
                          "the naive loop")


def containment(quick: bool) -> None:
    seconds = 3 if quick else 10
    model = ROOT / "models" / "overrun_containment.mh"
    from metah_py.runtime import load_application

    app = load_application(str(model))
    print(f"2. Overrun containment: {model.name} (vision.detect runs 3x its 30 ms budget), "
          f"{seconds} s ({load()})")
    for isolation, secs in (("process", seconds), ("none", min(seconds, 3))):
        res = run(app, options=RunOptions(duration_ns=secs * 1_000_000_000,
                                          isolation=isolation))
        by = {p.name: p for p in res.stats.processes}
        ob, vi = by["obstacle"], by["vision"]
        print(f"  --isolation {isolation:7s} ({res.scheduling}, {secs} s): obstacle (10 ms) "
              f"{ob.misses} misses of {ob.jobs}, worst response {fmt_ns(ob.response_max_ns)}; "
              f"navigate {by['navigate'].misses} misses; vision {vi.overruns} overruns, "
              f"{vi.misses} misses")


def overhead() -> None:
    text = """type T;
processor cpu is end cpu;
process a is o : out data T; attributes period => 1 ms; execution_time => 20 us; end a;
process b is o : out data T; attributes period => 2 ms; execution_time => 20 us; end b;
process c is
  x : in data T; y : in data T; z : in data T; o1 : out data T; o2 : out data T;
attributes period => 1 ms; execution_time => 50 us; end c;
process d is i1 : in data T; i2 : in data T;
attributes period => 4 ms; execution_time => 20 us; end d;
application a1 is processes a, b, c, d;
  connections a.o -> c.x; b.o -> c.y; a.o -> c.z { timing => sampled; };
    c.o1 -> d.i1; c.o2 -> d.i2;
  on cpu; end a1;"""
    app = spec(text)
    print(f"3. Runtime overhead per job (CPU time outside the nodes: inputs resolved by "
          f"stamp, outputs pickled and published, records) ({load()})")
    for isolation in ("none", "process"):
        res = run(app, options=RunOptions(duration_ns=1_000_000_000, isolation=isolation,
                                          synthetic="worst"))
        for p in res.stats.processes:
            recs = sorted(r.overhead_ns for r in res.records
                          if r.process == app.index(p.name) and r.end_ns >= 0)
            print(f"  --isolation {isolation:7s} {p.name} ({len(app.process(p.name).ports)} "
                  f"ports, {p.jobs} jobs): p50 {fmt_ns(quantile(recs, 50))}, "
                  f"p99 {fmt_ns(quantile(recs, 99))}, max {fmt_ns(recs[-1] if recs else None)}")
    t = time.perf_counter()
    res = run(app, options=RunOptions(duration_ns=20_000_000_000, isolation="none",
                                      clock="virtual", synthetic="worst"))
    per = (time.perf_counter() - t) / len(res.records) * 1e6
    print(f"  executive work per job on the virtual clock (everything but the nodes, "
          f"{len(res.records)} jobs): {per:.1f} us")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter runs (about 25 s)")
    args = ap.parse_args(argv)
    print(f"bench_runtime: {os.cpu_count()} CPUs, {load()}; Python {sys.version.split()[0]}")
    t0 = time.perf_counter()
    lateness(args.quick)
    containment(args.quick)
    overhead()
    print(f"bench_runtime: done in {time.perf_counter() - t0:.0f} s ({load()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
