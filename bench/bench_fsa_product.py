"""Benchmark of the FSA product (``metah_py.translate.fsa_modes``); prints its figures.

1. The shared corpus (``$METAH_MLAB_DIR`` or ``../shared/mlab``): per robot the reachable
   combinations and the time of :func:`reachable_product`, against the naive baseline of
   building the whole product graph and asking networkx for the start's descendants.
2. Synthetic robots: ``k`` FSAs of ``n`` states (a ring with one skip rule per state, so
   every combination is reachable): n**k combinations, up to the 4096 limit; and one size
   past the limit, which stops at limit + 1 (``TooManyCombinations``).

    .venv/bin/python bench/bench_fsa_product.py [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import networkx as nx

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from metah_py.translate.fsa_modes import (
    MAX_COMBINATIONS,
    Machine,
    TooManyCombinations,
    Transition,
    always_true_triggers,
    machine,
    reachable_product,
)
from metah_py.translate.network import network_from_json
from metah_py.translate.periods import top_level_fsas

ROOT = Path(__file__).resolve().parent.parent
T = TypeVar("T")


def naive(machines: list[Machine]) -> int:
    """Reachable combinations by building the full product graph (the baseline)."""
    g: nx.DiGraph = nx.DiGraph()
    for combo in itertools.product(*[m.states for m in machines]):
        g.add_node(combo)
        for k, m in enumerate(machines):
            for t in m.transitions:
                if t.source == combo[k]:
                    g.add_edge(combo, (*combo[:k], t.target, *combo[k + 1:]))
    start = tuple(m.start for m in machines)
    return 1 + len(nx.descendants(g, start))


def ring(k: int, n: int) -> list[Machine]:
    out = []
    for f in range(k):
        states = tuple(f"s{i}" for i in range(n))
        trans = []
        for i in range(n):
            trans.append(Transition(f"F{f}", states[i], states[(i + 1) % n], f"t{f}_{i}", 0))
            if n > 2:
                trans.append(Transition(f"F{f}", states[i], states[(i + 2) % n],
                                        f"u{f}_{i}", 1))
        out.append(Machine(f"F{f}", states[0], states, tuple(t for t in trans
                                                           if t.source != t.target)))
    return out


def timed(fn: Callable[[list[Machine]], T], ms: list[Machine], repeat: int = 3
          ) -> tuple[float, T]:
    """Best wall time of ``repeat`` calls, and the value."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        value = fn(ms)
        best = min(best, time.perf_counter() - t0)
    return best, value


def corpus(quick: bool) -> None:
    mlab = Path(os.environ.get("METAH_MLAB_DIR", str(ROOT.parent / "shared" / "mlab")))
    files = sorted((mlab / "expected").glob("**/*.json"))
    if not files:
        print(f"corpus: not found at {mlab}, skipped")
        return
    rows = []
    for path in files:
        data = json.loads(path.read_text(encoding="utf-8"))
        if "nodes" not in data:
            continue
        net = network_from_json(data)
        top = top_level_fsas(net)
        if len(top) < 2:
            continue
        always = always_true_triggers(net)
        ms = [machine(f, always.__contains__) for f in top]
        t_bfs, prod = timed(reachable_product, ms)
        t_naive, count = timed(naive, ms)
        assert count == len(prod.combinations), path
        rows.append((path.stem, len(prod.combinations), t_bfs, t_naive))
        if quick and len(rows) >= 5:
            break
    total_bfs = sum(r[2] for r in rows)
    total_naive = sum(r[3] for r in rows)
    print(f"corpus: {len(rows)} robots with several top-level FSAs, "
          f"{sum(r[1] for r in rows)} combinations")
    print(f"  reachable_product {total_bfs * 1e3:.2f} ms in total, "
          f"naive full product {total_naive * 1e3:.2f} ms")
    big = max(rows, key=lambda r: r[1])
    print(f"  largest: {big[0]} {big[1]} combinations, {big[2] * 1e6:.0f} us "
          f"(naive {big[3] * 1e6:.0f} us)")


def synthetic(quick: bool) -> None:
    sizes = [(2, 8), (3, 8)] if quick else [(2, 12), (3, 10), (2, 64), (4, 8), (3, 16)]
    for k, n in sizes:
        ms = ring(k, n)
        t_bfs, prod = timed(reachable_product, ms, repeat=1 if n ** k > 1000 else 3)
        t_naive, count = timed(naive, ms, repeat=1)
        assert count == len(prod.combinations)
        print(f"synthetic {k} FSAs x {n} states: {count} combinations, "
              f"reachable_product {t_bfs * 1e3:.2f} ms, naive {t_naive * 1e3:.2f} ms")
    k, n = (2, 70) if quick else (3, 17)
    t0 = time.perf_counter()
    try:
        reachable_product(ring(k, n))
        raise AssertionError("expected the limit")
    except TooManyCombinations as exc:
        print(f"synthetic {k} FSAs x {n} states ({n ** k} combinations): stopped at "
              f"{exc.found} (limit {MAX_COMBINATIONS}) in "
              f"{(time.perf_counter() - t0) * 1e3:.2f} ms")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few robots, small sizes")
    args = ap.parse_args()
    corpus(args.quick)
    synthetic(args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
