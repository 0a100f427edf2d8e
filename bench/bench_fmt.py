"""``metah fmt`` on a large commented model: what keeping the comments costs.

Usage: python bench/bench_fmt.py [N]   (default 5000 processes, two comments each)

Compares, in the same run, a plain load + print (comments dropped: the formatter before it
kept them) with load + layout + comment-weaving print.
"""

from __future__ import annotations

import sys
import time

from bench_parse import generate

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text, load_with_layout
from metah_py.lang.parser import metamodel
from metah_py.lang.printer import format_system


def commented(n: int) -> str:
    text = generate(n)
    return (text.replace("\nprocess ", "\n-- a process\nprocess ")
            .replace("  period =>", "  period =>  -- its rate\n "))


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5000
    text = commented(n)
    metamodel(comments=False)
    c0 = time.process_time()
    system = load_text(text, "<b>", Diagnostics())
    assert system is not None
    plain = format_system(system, only_path="<b>")
    c1 = time.process_time()
    loaded = load_with_layout("<b>", Diagnostics(), text=text)
    assert loaded is not None
    c2 = time.process_time()
    kept = format_system(loaded[0], only_path="<b>", layout=loaded[1])
    c3 = time.process_time()
    assert kept.count("--") == text.count("--") and plain.count("--") == 0
    print(f"model: {n} processes, {text.count('--')} comments, {len(text) / 1e6:.2f} MB")
    print(f"baseline (comments dropped): load+print {c1 - c0:.2f} s cpu")
    print(f"fmt (comments kept):         load+layout {c2 - c1:.2f} s, print {c3 - c2:.2f} s, "
          f"total {c3 - c1:.2f} s cpu")


if __name__ == "__main__":
    main()
