"""``metah lsp``: run the ``.mh`` language server on stdin/stdout (docs/editor.md)."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any) -> None:
    p = sub.add_parser("lsp", help="run the .mh language server (LSP over stdio)",
                       description="Run the .mh language server (the Language Server "
                       "Protocol over stdin/stdout): see docs/editor.md.")
    p.add_argument("--stdio", action="store_true",
                   help="speak over stdin/stdout (the default and only transport)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from metah_py.lsp.server import main

    return main()
