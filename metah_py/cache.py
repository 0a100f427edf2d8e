"""The per-user cache directory: blobs that are expensive to rebuild, stored by key.

Where: ``$METAH_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/metah-py``, else
``~/.cache/metah-py`` (never inside the installed package). ``METAH_NO_CACHE=1`` turns
the cache off (nothing read, nothing written). Deleting the directory clears it.

Every entry is one file that starts with a header giving the lengths and the CRC-32 of
its payload, then its full key (every byte of what the entry depends on, e.g. the
grammar text itself: compared, not hashed), so a stale entry (another key), a truncated
or corrupted file is detected and reported as missing: the caller rebuilds and stores it
again. (``zlib`` rather than ``hashlib``: it is imported anyway, and importing
``hashlib``, which loads OpenSSL, was ~5 ms of a 0.3 s start; the CRC guards against
accidental damage, the owner check below against other users.) A
file is written to a temporary name in the same directory and renamed into place, so a
concurrent reader (two pytest-xdist workers, two editors) sees either the old complete
entry or the new complete one, never half a file. A cache that cannot be read or written
(read-only home, full disk, a file owned by another user) never fails a command: it
simply does not cache.
"""

from __future__ import annotations

import os
import zlib
from pathlib import Path

__all__ = ["cache_dir", "disabled", "entry_name", "read", "write"]

_MAGIC = b"metah-py cache 2\n"


def disabled() -> bool:
    """Is the cache turned off (``METAH_NO_CACHE`` set to anything but ``""``/``0``)?"""
    return os.environ.get("METAH_NO_CACHE", "") not in ("", "0")


def cache_dir() -> Path:
    """The directory of the per-user cache (see the module's documentation); raises
    ``RuntimeError`` when there is no home directory to put it in."""
    explicit = os.environ.get("METAH_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "metah-py"


def _dir() -> Path | None:
    try:
        return cache_dir()
    except (RuntimeError, KeyError):  # no HOME and no password entry: no cache
        return None


def entry_name(prefix: str, key: bytes) -> str:
    """A file name for ``key`` (``prefix-<CRC-32 of key>.pickle``): entries of different
    keys (another textX, another grammar) live side by side instead of replacing each
    other; a clash of names only costs a rebuild, since the full key is compared."""
    return f"{prefix}-{zlib.crc32(key):08x}.pickle"


def _header(key: bytes, payload: bytes) -> bytes:
    return _MAGIC + f"{len(key)} {len(payload)} {zlib.crc32(payload):08x}\n".encode() + key


def read(name: str, key: bytes) -> bytes | None:
    """The payload stored as ``name`` for ``key``, or ``None`` when there is none, it was
    stored for another key, it is damaged, it belongs to another user, or the cache is
    off or unreadable."""
    d = None if disabled() else _dir()
    if d is None:
        return None
    try:
        with open(d / name, "rb") as f:
            if hasattr(os, "geteuid") and os.fstat(f.fileno()).st_uid != os.geteuid():
                return None  # never load what another user could have written
            data = f.read()
    except (OSError, ValueError):
        return None
    if not data.startswith(_MAGIC):
        return None
    line, sep, rest = data[len(_MAGIC):].partition(b"\n")
    fields = line.split(b" ")
    if not sep or len(fields) != 3:
        return None
    try:
        n_key, n_payload, crc = int(fields[0]), int(fields[1]), int(fields[2], 16)
    except ValueError:
        return None
    if n_key != len(key) or len(rest) != n_key + n_payload or rest[:n_key] != key:
        return None
    payload = rest[n_key:]
    if zlib.crc32(payload) != crc:
        return None
    return payload


def write(name: str, key: bytes, payload: bytes) -> bool:
    """Store ``payload`` as ``name`` for ``key``, atomically (a temporary file renamed
    into place). ``False`` when the cache is off or cannot be written; never raises."""
    d = None if disabled() else _dir()
    if d is None:
        return False
    tmp = d / f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp"
    try:
        d.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(_header(key, payload))
                f.write(payload)
            os.replace(tmp, d / name)
        finally:
            if tmp.exists():
                tmp.unlink()
    except OSError:
        return False
    return True
