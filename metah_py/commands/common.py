"""Helpers shared by subcommands: loading models with diagnostics."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path

from metah_py import codes, exit_status
from metah_py.diagnostics import Diagnostic, Diagnostics, render_text
from metah_py.lang.times import TimeError, parse_time
from metah_py.model import System
from metah_py.output import OutputError, write_outputs
from metah_py.validate.load import Loaded as Loaded
from metah_py.validate.load import load_checked as load_file_checked

STDIN = "-"
"""The file name that reads the model from standard input (shown as ``<stdin>``)."""
STDIN_PATH = "<stdin>"


def read_stdin(diags: Diagnostics) -> str | None:
    """The model text on standard input (UTF-8), or ``None`` with its diagnostic."""
    from metah_py.lang.parser import decode

    return decode(sys.stdin.buffer.read(), STDIN_PATH, diags)


def load_checked(path: str) -> Loaded:
    """:func:`metah_py.validate.load.load_checked`, where ``-`` reads the model from
    standard input (imports relative to the working directory)."""
    if path != STDIN:
        return load_file_checked(path)
    from metah_py.lang import load_text
    from metah_py.validate import validate

    diags = Diagnostics()
    text = read_stdin(diags)
    system = None if text is None else load_text(text, STDIN_PATH, diags)
    if system is not None:
        # every error in one pass: reference problems alongside value errors
        diags.extend(validate(system))
    return Loaded(STDIN_PATH, system, diags.sorted())


def print_diagnostics(diags: list[Diagnostic]) -> None:
    sys.stderr.write(render_text(diags))


EXIT_OK, EXIT_ERRORS, EXIT_USAGE = exit_status.OK, exit_status.ERRORS, exit_status.USAGE
EXIT_VERDICT_FALSE, EXIT_MISMATCH = exit_status.VERDICT_FALSE, exit_status.MISMATCH


def usage_error(command: str, message: str) -> int:
    """Print ``metah COMMAND: error: message`` and return the usage exit status."""
    sys.stderr.write(f"metah {command}: error: {message}\n")
    return EXIT_USAGE


def refuse_event_triggered(system: System, what: str) -> int | None:
    """``released_by`` processes are analysed (holistic) but not executed yet: one located
    error per such process and the exit status, or ``None``."""
    bad = [p for p in system.processes if p.released_by is not None]
    if not bad:
        return None
    diags = Diagnostics()
    for p in bad:
        diags.error(p.attr_spans.get("released_by", p.span), codes.RUN_EVENT_TRIGGERED,
                    f"cannot {what} process '{p.name}': the runtime releases processes on "
                    "their period only, not by message arrival (released_by); analyse it "
                    "with metah analyze")
    print_diagnostics(list(diags))
    return EXIT_ERRORS


def load_model(path: str, purpose: str, *, allow_free: bool = False) -> System | int:
    """The validated model of ``path`` (warnings printed), or the exit status after
    printing its errors. ``purpose`` completes "the model has no application to ...".
    A model with free choices (``metah synthesize``) is an error unless ``allow_free``."""
    loaded = load_checked(path)
    print_diagnostics(loaded.diagnostics)
    if not loaded.ok or loaded.system is None:
        return EXIT_ERRORS
    if not loaded.system.applications:
        sys.stderr.write(f"{path}: error: the model has no application to {purpose} "
                         f"[{codes.NO_APPLICATION}]\n")
        return EXIT_ERRORS
    if not allow_free:
        from metah_py.synth.determine import free_items

        free = [it for app in loaded.system.applications
                for it in free_items(loaded.system, app)]
        if free:
            shown = ", ".join(it.name for it in free[:6]) + (", ..." if len(free) > 6 else "")
            sys.stderr.write(f"{free[0].span}: error: the model has free choices ({shown}); "
                             f"choose them with 'metah synthesize {path} -o OUT.mh' before "
                             f"you {purpose} it [{codes.FREE_MODEL}]\n")
            return EXIT_ERRORS
    return loaded.system


def known_modes(system: System) -> set[str]:
    """The mode names ``--mode`` accepts: every declared mode, and ``default`` only for an
    application without modes (its one implicit mode)."""
    names = {m.name for a in system.applications for m in a.modes}
    if any(not a.modes for a in system.applications):
        names.add("default")
    return names


def distinct_outputs(command: str, outputs: dict[str, Path | None],
                     inputs: tuple[str, ...] = ()) -> None:
    """:class:`UsageError` when two output options name the same file, or an output
    names an input (one would silently overwrite the other)."""
    seen: dict[Path, str] = {}
    for src in inputs:
        seen[Path(src).resolve()] = f"the input {src}"
    for option, path in outputs.items():
        if path is None:
            continue
        key = path.resolve()
        if key in seen:
            raise UsageError(command, f"{option} {path} is also {seen[key]}: give each "
                                      f"output its own file [{codes.USAGE}]")
        seen[key] = option


def check_modes(command: str, system: System, modes: list[str] | None, path: str) -> int | None:
    """``None`` if every requested mode exists, else the usage exit status (printed)."""
    if not modes:
        return None
    known = known_modes(system)
    unknown = [m for m in modes if m not in known]
    if not unknown:
        return None
    return usage_error(command, f"no mode {', '.join(unknown)} in {path} (modes: "
                                f"{', '.join(sorted(known))}) [{codes.UNKNOWN_MODE}]")


class UsageError(Exception):
    """A bad command-line value; ``metah`` prints it and exits with status 2."""

    def __init__(self, command: str, message: str) -> None:
        super().__init__(message)
        self.command = command


def positive_time(command: str, option: str, text: str | None) -> int | None:
    """Parse a positive time option exactly (ns); ``None`` when not given;
    :class:`UsageError` when malformed or not positive."""
    if text is None:
        return None
    try:
        value = parse_time(text)
    except TimeError as exc:
        raise UsageError(command, f"{option}: {exc} [{exc.code}]") from None
    if value <= 0:
        raise UsageError(command, f"{option} must be positive [{codes.USAGE}]")
    return value


def write_files(who: str, files: Mapping[Path, str | bytes], *, list_paths: bool = False
                ) -> int:
    """Write every file or none (:func:`metah_py.output.write_outputs`), the one output
    step of every command: on failure print ``WHO: error: ...`` and return the model-error
    status (1); with ``list_paths`` print each written path (sorted) on stdout."""
    try:
        write_outputs(dict(files))
    except OutputError as exc:
        sys.stderr.write(f"{who}: error: {exc}\n")
        return EXIT_ERRORS
    if list_paths:
        for path in sorted(files):
            sys.stdout.write(f"{path}\n")
    return EXIT_OK
