"""The ``metah`` command line: ``main(argv) -> int``.

Only this module and :mod:`metah_py.commands` parse arguments and print. Each
subcommand lives in its own module under ``metah_py/commands/`` with
``add_parser(subparsers)`` and ``run(args) -> int``. Exit statuses:
:mod:`metah_py.exit_status` (one table, listed in ``docs/cli.md``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from metah_py import __version__, exit_status
from metah_py.commands.common import UsageError, usage_error

# Subcommand modules, in the order ``metah --help`` lists them.
COMMANDS = ("check", "fmt", "analyze", "synthesize", "gen", "simulate", "run", "calibrate",
            "report", "lsp", "examples")

EXIT_OK = exit_status.OK
EXIT_ERRORS = exit_status.ERRORS
EXIT_USAGE = exit_status.USAGE
EXIT_INFEASIBLE = exit_status.VERDICT_FALSE
EXIT_INTERNAL = exit_status.INTERNAL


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
        return exit_status.INTERRUPTED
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
