"""The exit statuses of ``metah`` and ``mlab2mh``: one table for every command.

``docs/cli.md`` lists the same table (a test keeps them equal). A command returns the
most specific status that applies; a failing verdict (3) is reported only when the
input was valid and the output (if any) was written.
"""

from __future__ import annotations

from typing import Final

__all__ = ["ERRORS", "GAVE_UP", "INTERNAL", "INTERRUPTED", "MISMATCH", "OK", "RUN_FAILED",
           "TABLE", "USAGE", "VERDICT_FALSE"]

OK: Final = 0
ERRORS: Final = 1
USAGE: Final = 2
VERDICT_FALSE: Final = 3
MISMATCH: Final = 4
RUN_FAILED: Final = 5
GAVE_UP: Final = 6
INTERNAL: Final = 70
INTERRUPTED: Final = 130

TABLE: Final[tuple[tuple[int, str], ...]] = (
    (OK, "success: every requirement holds"),
    (ERRORS, "errors in the input (located diagnostics) or an output that cannot be "
             "written; nothing is written"),
    (USAGE, "usage errors (bad option, unknown mode, conflicting options)"),
    (VERDICT_FALSE, "a verdict is false: an infeasible processor, a violated flow latency, "
                    "a queue that loses events without an allowing overflow policy "
                    "(analyze, report), a deadline missed (simulate), synthesis infeasible"),
    (MISMATCH, "the simulation contradicts the analysis (simulate, report): a bug in "
               "metah-py"),
    (RUN_FAILED, "metah run: the run missed deadlines, overran, or measured more than the "
                 "model declares"),
    (GAVE_UP, "a search gave up (synthesis or allocation unknown, timeout)"),
    (INTERNAL, "internal error (a bug; one line, never a traceback)"),
    (INTERRUPTED, "interrupted (Ctrl-C)"),
)
