"""The command lines: ``metah`` (:func:`main`) and ``mlab2mh`` (:func:`mlab2mh`).

Only this module and :mod:`metah_py.commands` parse arguments and print. Each
subcommand of either program lives in its own module under ``metah_py/commands/`` with
``add_parser(subparsers)`` and ``run(args) -> int``, and both programs run through one
dispatcher (:func:`_run`): the same usage errors, ``--traceback``, interruption and
internal-error handling. Exit statuses: :mod:`metah_py.exit_status` (one table, listed in
``docs/cli.md``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable, Sequence

from metah_py import __version__, exit_status

# Subcommand modules, in the order ``metah --help`` lists them.
COMMANDS = ("check", "fmt", "analyze", "synthesize", "allocate", "gen", "simulate", "run",
            "calibrate", "report", "watch", "lsp", "examples", "completion")

# ``mlab2mh`` subcommand modules (command names: translate, network, coverage,
# profile-skeleton), in the order ``mlab2mh --help`` lists them.
MLAB2MH_COMMANDS = ("translate", "network", "coverage", "profile_skeleton")

EXIT_OK = exit_status.OK
EXIT_ERRORS = exit_status.ERRORS
EXIT_USAGE = exit_status.USAGE
EXIT_INFEASIBLE = exit_status.VERDICT_FALSE
EXIT_INTERNAL = exit_status.INTERNAL


class _Parser(argparse.ArgumentParser):
    coded = False  # append the usage diagnostic code (mlab2mh, whose errors all carry one)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        from metah_py import codes

        code = f" [{codes.USAGE.code}]" if self.coded else ""
        sys.stderr.write(f"{self.prog}: error: {message}{code}\n")
        raise SystemExit(EXIT_USAGE)


class _CodedParser(_Parser):
    coded = True


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or (``only``) of that one command: a command's
    module imports what it needs, so building one parser keeps start-up short."""
    parser = _Parser(
        prog="metah",
        description="metah-py: architecture models of robot software that are provably on time.",
    )
    parser.add_argument("--version", action="version", version=f"metah-py {__version__}")
    parser.add_argument("--traceback", action="store_true",
                        help="on an internal error, also print the Python traceback (to "
                        "report the bug); also METAH_TRACEBACK=1")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        if only is None or name == only:
            module = importlib.import_module(f"metah_py.commands.{name}")
            module.add_parser(sub)
    return parser


def _split_traceback(argv: list[str]) -> tuple[list[str], bool]:
    """``--traceback`` is accepted anywhere before ``--``: (the other arguments, given)."""
    end = argv.index("--") if "--" in argv else len(argv)
    given = "--traceback" in argv[:end]
    return [a for i, a in enumerate(argv) if i >= end or a != "--traceback"], given


def build_mlab2mh_parser() -> argparse.ArgumentParser:
    """The parser of every ``mlab2mh`` command."""
    parser = _CodedParser(prog="mlab2mh",
                          description="Translate MissionLab missions into .mh models.")
    parser.add_argument("--version", action="version", version=f"metah-py {__version__}")
    parser.add_argument("--traceback", action="store_true",
                        help="on an internal error, also print the Python traceback")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_CodedParser)
    for name in MLAB2MH_COMMANDS:
        importlib.import_module(f"metah_py.commands.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``metah``."""
    raw = list(argv) if argv is not None else sys.argv[1:]
    if raw == ["--version"]:  # answered before any import
        sys.stdout.write(f"metah-py {__version__}\n")
        return EXIT_OK
    first = next((a for a in raw if not a.startswith("-")), None)
    return _run("metah", lambda: build_parser(first if first in COMMANDS else None), raw)


def mlab2mh(argv: Sequence[str] | None = None) -> int:
    """``mlab2mh``."""
    raw = list(argv) if argv is not None else sys.argv[1:]
    return _run("mlab2mh", build_mlab2mh_parser, raw)


def _run(prog: str, make_parser: Callable[[], argparse.ArgumentParser], raw: list[str]) -> int:
    from metah_py.commands.common import UsageError, usage_error

    raw, show_traceback = _split_traceback(raw)
    show_traceback = show_traceback or os.environ.get("METAH_TRACEBACK", "") not in ("", "0")
    parser = make_parser()
    try:
        args = parser.parse_args(raw)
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
    except Exception as exc:  # last resort: a traceback only when asked for
        if show_traceback:
            import traceback

            traceback.print_exc(file=sys.stderr)
        sys.stderr.write(
            f"{prog}: internal error: {type(exc).__name__}: {exc}\n"
            f"{prog}: this is a bug in metah-py; please report it with the input that caused it"
            + ("\n" if show_traceback else " (and the traceback: rerun with --traceback)\n")
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
