"""Progress on stderr for work that can take more than about a second: one helper for
every command (``with progress("analysing", total=len(modes)) as p: ... p.advance()``).

Shown only on a terminal (never in a pipe, a file or CI logs, so output stays clean for
tools), only once the work has lasted ``delay`` seconds (quick commands never flash a
line), redrawn at most every ``interval`` seconds, and erased when the work ends.
``METAH_PROGRESS=always`` or ``never`` overrides the terminal test. Wall-clock time
decides only whether and when a line is drawn, never a result.
"""

from __future__ import annotations

import os
import sys
import time
from types import TracebackType
from typing import TextIO

ENV = "METAH_PROGRESS"


def enabled(stream: TextIO) -> bool:
    """Progress goes to ``stream``: it is a terminal, or ``METAH_PROGRESS=always``."""
    force = os.environ.get(ENV, "").lower()
    if force in ("always", "1", "yes"):
        return True
    if force in ("never", "0", "no"):
        return False
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class Progress:
    """A one-line counter ``label: i/n item`` on a terminal's stderr."""

    def __init__(self, label: str, total: int | None = None, *,
                 stream: TextIO | None = None, delay: float = 1.0,
                 interval: float = 0.1) -> None:
        self.label = label
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.on = enabled(self.stream)
        self.delay = 0.0 if os.environ.get(ENV, "").lower() == "always" else delay
        self.interval = interval
        self.done = 0
        self.start = time.monotonic()
        self.last = -1.0
        self.width = 0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def advance(self, n: int = 1, item: str = "") -> None:
        """``n`` more units done; ``item`` names what comes next (or what just ended)."""
        self.done += n
        if not self.on:
            return
        now = time.monotonic()
        if now - self.start < self.delay or (now - self.last < self.interval
                                              and self.done != self.total):
            return
        self.last = now
        count = f"{self.done}/{self.total}" if self.total is not None else str(self.done)
        text = f"{self.label}: {count}{' ' + item if item else ''}"[:100]
        pad = max(self.width - len(text), 0)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self.width = len(text)

    def close(self) -> None:
        """Erase the line (if one was drawn)."""
        if self.on and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0


def progress(label: str, total: int | None = None, *, stream: TextIO | None = None,
             delay: float = 1.0) -> Progress:
    """A :class:`Progress` (the one entry point commands use)."""
    return Progress(label, total, stream=stream, delay=delay)
