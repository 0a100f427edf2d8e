"""The ``metah`` command line: ``main(argv) -> int``.

Only this module and :mod:`metah_py.commands` parse arguments and print. Each
subcommand lives in its own module under ``metah_py/commands/`` with
``add_parser(subparsers)`` and ``run(args) -> int``. Exit status: 0 success, 1 model
errors, 2 usage errors, 3 an infeasible schedule (``analyze``), 70 an internal error.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from metah_py import __version__
from metah_py.commands.common import UsageError, usage_error

# Subcommand modules, in the order ``metah --help`` lists them.
COMMANDS = ("check", "fmt", "analyze", "gen", "simulate", "run", "report")

EXIT_OK = 0
EXIT_ERRORS = 1
EXIT_USAGE = 2
EXIT_INFEASIBLE = 3
EXIT_INTERNAL = 70


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="metah",
        description="metah-py: architecture models of robot software that are provably on time.",
    )
    parser.add_argument("--version", action="version", version=f"metah-py {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        module = importlib.import_module(f"metah_py.commands.{name}")
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.run(args))
    except UsageError as exc:
        return usage_error(exc.command, str(exc))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # last resort: never a traceback for the user
        sys.stderr.write(
            f"metah: internal error: {type(exc).__name__}: {exc}\n"
            "metah: this is a bug in metah-py; please report it with the input that caused it\n"
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
