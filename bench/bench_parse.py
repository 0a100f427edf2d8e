"""Parse + validate time for a generated model of N processes and 2N connections.

Usage: python bench/bench_parse.py [N]   (default 5000; target: <= 3 s on 2 cores)
"""

from __future__ import annotations

import random
import sys
import time

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.lang.parser import metamodel
from metah_py.validate import validate


def generate(n: int, seed: int = 1) -> str:
    rng = random.Random(seed)
    out = ["type V;", "processor cpu is", "  scheduling => rate_monotonic;", "end cpu;"]
    for i in range(n):
        out += [
            f"process p{i} is",
            "  i0 : in data V;",
            "  i1 : in data V;",
            "  o : out data V;",
            "attributes",
            f"  period => {rng.choice([10, 20, 50, 100, 200])} ms;",
            f"  nodes => (a{i} => {rng.randint(1, 900)} us, b{i} => 0.25 us);",
            f"end p{i};",
        ]
    out.append("application big is")
    out.append("  processes " + ", ".join(f"p{i}" for i in range(n)) + ";")
    out.append("  connections")
    for i in range(n):
        for k in range(2):
            src = (i + 1 + k) % n
            out.append(f"    p{src}.o -> p{i}.i{k};")
    out.append("  on cpu;")
    out.append("end big;")
    return "\n".join(out) + "\n"


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5000
    text = generate(n)
    m0 = time.perf_counter()
    metamodel(comments=False)  # built once per process, on the first model
    m1 = time.perf_counter()
    c0, t0 = time.process_time(), time.perf_counter()
    diags = Diagnostics()
    system = load_text(text, "<bench>", diags)
    c1, t1 = time.process_time(), time.perf_counter()
    assert system is not None
    problems = validate(system)
    c2, t2 = time.process_time(), time.perf_counter()
    errors = [d for d in diags.items + problems if d.severity.value == "error"]
    print(f"model: {n} processes, {2 * n} connections, {len(text.splitlines())} lines, "
          f"{len(text) / 1e6:.2f} MB")
    print(f"grammar:     {m1 - m0:.3f} s wall (textX metamodel, once per process)")
    print(f"parse+lower: {t1 - t0:.3f} s wall, {c1 - c0:.3f} s cpu")
    print(f"validate:    {t2 - t1:.3f} s wall, {c2 - c1:.3f} s cpu")
    print(f"total:       {t2 - t0:.3f} s wall, {c2 - c0:.3f} s cpu  (target <= 3 s)  "
          f"errors: {len(errors)}")


if __name__ == "__main__":
    main()
