"""``metah simulate``: work in progress."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_parser(sub: Any) -> None:
    p = sub.add_parser("simulate", help="(in progress)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    sys.stderr.write("metah simulate: not implemented yet\n")
    return 2
