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

__all__ = ["OutputError", "file_part", "robot_stem", "write_outputs"]


def file_part(name: str) -> str:
    """A name made safe for a file name: every character outside ``[A-Za-z0-9_.-]``
    becomes ``_`` (``$AN_7`` -> ``_AN_7``); never empty, never starting with a dot."""
    out = "".join(ch if ch.isascii() and (ch.isalnum() or ch in "_-.") else "_" for ch in name)
    out = out.lstrip(".") or "_"
    return out


def robot_stem(module: str) -> str:
    """File stem of a robot, the one naming of ``mlab2mh`` and ``metah gen dot --network``:
    its MissionLab module name without ``$`` (``$AN_7`` -> ``AN_7``, as MissionLab names
    ``AN_7.cnl``) made safe by :func:`file_part`; ``robot`` when nothing is left."""
    stem = module.replace("$", "")
    return file_part(stem) if stem.strip("._ ") else "robot"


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
