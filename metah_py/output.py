"""The one writer that touches the disk (``metah fmt -i``, ``gen``, ``simulate``,
``report``, ``mlab2mh``, the textX generator).

All files or none: each goes to a temporary sibling first and is renamed only when every
file is staged. Text or ``bytes`` (PNG next to DOT and SVG); files get the usual
permissions (``0666 & ~umask``, where ``mkstemp`` alone would leave ``0600``); output
folders are checked before anything is staged; errors are reported as
:class:`OutputError` naming the path.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["OutputError", "write_outputs"]


class OutputError(RuntimeError):
    """An output file could not be written (message names the path and the reason)."""


def _check_dirs(paths: list[Path]) -> None:
    """Fail before anything is staged when a folder cannot be created or written."""
    for d in sorted({p.parent for p in paths}):
        probe = d
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            raise OutputError(f"cannot write into {d}: {probe} is not a folder")
        if not os.access(probe, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write into {d}: permission denied")


def _umask() -> int:
    current = os.umask(0o022)
    os.umask(current)
    return current


def write_outputs(files: dict[Path, str | bytes]) -> None:
    """Write every file or none (see the module docstring)."""
    paths = list(files)
    _check_dirs(paths)
    mode = 0o666 & ~_umask()
    staged: list[tuple[str, Path]] = []
    try:
        for path, data in files.items():
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
            staged.append((tmp, path))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            os.chmod(tmp, mode)
        for tmp, path in staged:
            os.replace(tmp, path)
    except OSError as exc:
        where = exc.filename or (paths[0].parent if paths else "")
        raise OutputError(f"cannot write {where}: {exc.strerror or exc}") from exc
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
