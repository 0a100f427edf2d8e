"""How much a synthesis may spend: a counted *work* budget and a wall-clock limit.

Work is counted in Z3 resource units (the solver's ``rlimit`` counter: a deterministic
measure of the solver's effort, independent of the machine's speed and load) plus a
fixed charge per judgement of the exact analysis (:data:`ORACLE_UNITS` per process
analysed). With only a work budget, a synthesis is reproducible: the same model and
options give the same status and values on a quiet or a loaded machine. The wall-clock
limit (``--timeout``) is the user's outer bound; when it stops a search, the answer
depends on the machine, and the result says so (:attr:`Budget.stopped_by`).

Budgets nest: a part of a search (the heuristic, the explanation, one relaxation) gets a
:meth:`Budget.share` of what is left, charged to every enclosing budget as well.
"""

from __future__ import annotations

import time
from typing import Any

import z3

__all__ = ["ORACLE_UNITS", "Budget"]

ORACLE_UNITS = 200
"""Work charged per process for one judgement by the exact analysis (about what Z3
spends in the same time on this kind of machine, roughly a million units per second;
measured on the 12-process model of ``tests/synth/test_synth_units.py``)."""

_NO_TIMEOUT = 4_294_967_295  # Z3's "no timeout" (UINT_MAX ms)
RLIMIT_REASON = "max. resource limit exceeded"


def _count(solver: Any) -> int:
    """Z3's resource counter (shared by every solver of the context)."""
    try:
        return int(solver.statistics().get_key_value("rlimit count"))
    except z3.Z3Exception:
        return 0


class Budget:
    """Work (Z3 resource units) and wall-clock limits; either may be ``None`` (none)."""

    def __init__(self, work: int | None = None, timeout_s: float | None = None,
                 parent: Budget | None = None) -> None:
        self.work = work
        self.used = 0
        self.deadline = None if timeout_s is None else time.monotonic() + timeout_s
        self.parent = parent
        self.stopped_by: str | None = None
        """``work`` or ``time`` once a limit stopped something."""
        self.gave_up = False
        """A search within this budget gave up undecided (a limit, or Z3 "unknown")."""

    # --- what is left ---------------------------------------------------------------

    def remaining_work(self) -> int | None:
        own = None if self.work is None else self.work - self.used
        up = self.parent.remaining_work() if self.parent is not None else None
        if own is None:
            return up
        return own if up is None else min(own, up)

    def remaining_s(self) -> float | None:
        own = None if self.deadline is None else self.deadline - time.monotonic()
        up = self.parent.remaining_s() if self.parent is not None else None
        if own is None:
            return up
        return own if up is None else min(own, up)

    def expired(self) -> bool:
        w = self.remaining_work()
        if w is not None and w <= 0:
            self._stop("work")
            return True
        s = self.remaining_s()
        if s is not None and s <= 0:
            self._stop("time")
            return True
        return False

    def _stop(self, why: str) -> None:
        if self.stopped_by is None:
            self.stopped_by = why

    @property
    def limited(self) -> bool:
        return self.remaining_work() is not None or self.remaining_s() is not None

    # --- spending -------------------------------------------------------------------

    def charge(self, units: int) -> None:
        b: Budget | None = self
        while b is not None:
            b.used += units
            b = b.parent

    def check(self, solver: Any, *assumptions: Any) -> Any:
        """``solver.check(*assumptions)`` within what is left (``z3.unknown`` when nothing
        is), its work charged."""
        if self.expired():
            return z3.unknown
        w = self.remaining_work()
        s = self.remaining_s()
        solver.set("rlimit", 0 if w is None else max(1, w))
        solver.set("timeout", _NO_TIMEOUT if s is None else max(1, int(s * 1000)))
        before = _count(solver)
        r = solver.check(*assumptions)
        self.charge(max(0, _count(solver) - before))
        if r == z3.unknown:
            # Z3 says "max. resource limit exceeded", "timeout" or "canceled" depending on
            # the solver; which limit it was is told by what is left
            w2, s2 = self.remaining_work(), self.remaining_s()
            if solver.reason_unknown() == RLIMIT_REASON or (w2 is not None and w2 <= 0):
                self._stop("work")
            elif s2 is not None and s2 <= 0.01:
                self._stop("time")
        return r

    def share(self, fraction: float, *, work: int | None = None,
              seconds: float | None = None) -> Budget:
        """A part of what is left: ``fraction`` of the remaining work and time, capped by
        ``work`` units and ``seconds`` when given (so an unlimited budget still bounds
        an optional part, deterministically by its work cap)."""
        w = self.remaining_work()
        own_w = None if w is None else max(0, int(w * fraction))
        if work is not None:
            own_w = work if own_w is None else min(own_w, work)
        s = self.remaining_s()
        own_s = None if s is None else max(0.0, s * fraction)
        if seconds is not None:
            own_s = seconds if own_s is None else min(own_s, seconds)
        return Budget(own_w, own_s, parent=self)
