"""What executing the mode-change protocol costs the runtime (docs/runtime.md "Modes").

Virtual clock (deterministic, no waiting), fully preemptive (``--isolation process``):
the executive's wall time per job for a model whose trigger fires a declared transition
back and forth every ``EVERY`` trigger jobs (a -> b -> a ...), against the same model
whose trigger never fires (baseline: one mode, the same release and input paths). The
difference is the protocol's cost: release segments rebuilt per switch, the request
decided under the lock, inputs resolved against segments, the changes measured.

    .venv/bin/python bench/bench_mode_runtime.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
import types
from typing import Any

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.runtime import RunOptions, run
from metah_py.runtime.build import build_application

MS = 1_000_000
EVERY = 10

MODEL = """\
type T;
processor cpu is scheduling => fixed_priority; end cpu;
process trig is
  go : out data T; back : out data T;
attributes period => 10 ms; execution_time => 100 us; priority => 9; end trig;
process s is
  o : out data T;
attributes period => 5 ms; execution_time => 200 us; priority => 8; end s;
process a is
  i : in data T;
attributes period => 20 ms; execution_time => 1 ms; priority => 5; end a;
process b is
  i : in data T;
attributes period => 20 ms; execution_time => 2 ms; priority => 4; end b;
application app is
  processes trig, s, a, b;
  connections s.o -> a.i; s.o -> b.i;
  on cpu;
  modes
    initial mode ma is processes trig, s, a; end ma;
    mode mb is processes trig, s, b; end mb;
    mode ma -> mb when trig.go;
    mode mb -> ma when trig.back;
end app;
"""


def _impl(fire: bool) -> str:
    def trig(ctx: Any) -> None:
        go = fire and ctx.job % EVERY == EVERY - 1
        ctx.outputs["go"] = go and ctx.mode == "ma"
        ctx.outputs["back"] = go and ctx.mode == "mb"

    def noop(ctx: Any) -> None:
        return None

    def s(ctx: Any) -> None:
        ctx.outputs["o"] = ctx.job

    name = f"bench_mode_runtime_{int(fire)}"
    mod = types.ModuleType(name)
    mod.IMPLEMENTATIONS = {"trig": trig, "s": s, "a": noop, "b": noop}  # type: ignore[attr-defined]
    sys.modules[name] = mod
    return name


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="a 10 s run instead of 100 s")
    args = ap.parse_args()
    diags = Diagnostics()
    system = load_text(MODEL, "<bench>", diags)
    assert system is not None and not diags.has_errors, diags.items
    app = build_application(system)
    duration = (10 if args.quick else 100) * 1000 * MS
    print(f"virtual clock, fully preemptive, {duration // (1000 * MS)} s simulated; "
          f"a -> b -> a every {EVERY} trigger jobs")
    for fire in (False, True):
        t0 = time.perf_counter_ns()
        res = run(app, options=RunOptions(duration_ns=duration, isolation="process",
                                          clock="virtual", impl=_impl(fire)))
        wall = time.perf_counter_ns() - t0
        jobs = len(res.records)
        label = "with mode changes" if fire else "baseline (no change)"
        print(f"  {label:22} {jobs:7} jobs, {len(res.mode_changes):5} changes, "
              f"{wall / jobs / 1000:6.1f} us per job, within the analysis: {res.stats.ok}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
