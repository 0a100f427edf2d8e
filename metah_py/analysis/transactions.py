"""Offset-based response-time analysis of transactions on one processor (static offsets,
release jitter): Tindell 1994, "Adding time-offsets to schedulability analysis" (YCS
221, University of York), in the formulation of Palencia & González Harbour 1998,
"Schedulability analysis for tasks with static and dynamic offsets" (RTSS), restricted
to one processor (``docs/analysis.md``, "Offsets").

Used where the offset pattern is too long to simulate exactly, or has release jitter
(:mod:`.offsets`). Safe: every bound is at least the worst response of every job, for any
release inside the jitter and any execution time up to the declared one.

**Transactions.** Processes of one processor with the *same period* ``T`` form one
transaction: their arrivals ``O_j + k T`` keep fixed distances (the offsets modulo
``T``), which is what the analysis exploits. Processes of different periods are
different transactions, whose relative phasing the analysis takes as the worst one --
unless they are *merged*: over a common period ``P = lcm`` a process of period ``T`` is
``P / T`` members with offsets ``O + m T``, and their distances are fixed again
(:func:`transactions_of`: period classes merged while a transaction has at most
:data:`MAX_MEMBERS` members). In a merged transaction the process under analysis is
several members; its other members count as higher priority (they include every
earlier job of its own that can delay the one analysed: safe, but it can exceed the
by-period figure), so each process gets the smaller of its by-period and merged bounds.
Offsets enter modulo the transaction's period (an offset of a period or more only
removes jobs at the start: taking them as present is safe).

**Interference of a transaction** ``i`` on a task ``b`` (priorities: the analysed order;
``hp_i(b)`` the tasks of ``i`` of higher priority than ``b``) when the critical instant
``t = 0`` is the release of ``k in hp_i(b)`` after its largest jitter:

    phi_jk  = T_i - ((O_k + J_k - O_j) mod T_i)                    in (0, T_i]
    W_ik(t) = sum_{j in hp_i(b)} (floor((J_j + phi_jk) / T_i) + ceil((t - phi_jk) / T_i)) C_j

and, for a transaction other than ``b``'s own, the *upper-bound approximation*
``W*_i(t) = max_k W_ik(t)`` (pointwise: the worst initiator for each ``t`` separately,
which only over-approximates). For ``b``'s own transaction ``a`` the initiator ``c`` is
enumerated *exactly* over ``hp_a(b)`` and ``b`` itself (so this is Palencia & González
Harbour's upper-bound approximation, exact over the candidates of the own transaction).

**Busy period and jobs** for candidate ``c`` (``phi = phi_bc``):

    L   = W_ac(L) + sum_{i != a} W*_i(L) + (floor((J_b + phi) / T_a) + ceil((L - phi) / T_a)) C_b
    p  in  p0 = 1 - floor((J_b + phi) / T_a)  ..  pL = ceil((L - phi) / T_a)
    w(p) = (p - p0 + 1) C_b + W_ac(w) + sum_{i != a} W*_i(w)
    R(p) = w(p) - phi - (p - 1) T_a          (from the job's arrival; it includes its jitter)

and ``R_b = max_{c, p} R(p)``. Every term is at most its synchronous counterpart
(``floor(x) + ceil(y) <= ceil(x + y)``), so these bounds never exceed the synchronous
analysis with jitter; :mod:`.offsets` still compares them and keeps the synchronous
bound (saying why) if one did. All times are integer nanoseconds; every fixed point is
bounded by :data:`MAX_ITERATIONS` and a task whose busy period does not close is
reported as not bounded.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from math import gcd

from metah_py.analysis.taskset import Task, TaskSet

__all__ = ["MAX_ITERATIONS", "Transaction", "TransactionBound", "transaction_responses",
           "transactions_of"]

MAX_ITERATIONS = 100_000
"""Fixed-point steps per busy period or job (beyond: not bounded)."""

MAX_JOBS = 100_000
"""Jobs of the task under analysis per busy period (beyond: not bounded)."""

MAX_MEMBERS = 16
"""Members (job phases) a merged transaction may have."""


@dataclass(frozen=True, slots=True)
class Transaction:
    """Processes of one period on one processor (declaration order)."""

    period_ns: int
    tasks: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class TransactionBound:
    """The bound of one task: ``response_ns`` (``None``: the busy period did not close
    within the caps), the initiator of the worst critical instant in the task's own
    transaction, and the busy period it was found in."""

    task: str
    response_ns: int | None
    initiator: str | None = None
    busy_period_ns: int | None = None


def transactions_of(ts: TaskSet, *, merged: bool = True) -> tuple[Transaction, ...]:
    """The transactions of ``ts``. By period (``merged=False``): one per distinct period,
    ordered by first member. Merged: the period classes, shortest period first, each
    joined to the first transaction whose common period ``P = lcm`` keeps it at most
    :data:`MAX_MEMBERS` members (a process of period ``T`` counts ``P / T``), else a new
    one; members in declaration order."""
    groups: dict[int, list[str]] = {}
    for t in ts.tasks:
        groups.setdefault(t.period_ns, []).append(t.name)
    if not merged:
        return tuple(Transaction(p, tuple(names)) for p, names in groups.items())
    out: list[tuple[int, list[int]]] = []  # (P, periods of its classes)
    for period in sorted(groups):
        for k, (big, classes) in enumerate(out):
            common = big * period // gcd(big, period)
            members = sum(len(groups[c]) * (common // c) for c in [*classes, period])
            if members <= MAX_MEMBERS:
                out[k] = (common, [*classes, period])
                break
        else:
            out.append((period, [period]))
    order = {t.name: i for i, t in enumerate(ts.tasks)}
    return tuple(Transaction(big, tuple(sorted((n for c in classes for n in groups[c]),
                                               key=order.__getitem__)))
                 for big, classes in sorted(out, key=lambda x: min(
                     order[n] for c in x[1] for n in groups[c])))


@dataclass(frozen=True, slots=True)
class _Sub:
    """One member of a transaction of period ``period``: a process's jobs ``m, m + q,
    m + 2q, ...`` (``q = period / T``) when transactions are merged, else all of them."""

    name: str
    """The process."""
    offset_ns: int
    jitter_ns: int
    cost_ns: int
    rank: int


def _phase(period: int, init: _Sub, j: _Sub) -> int:
    """``phi_jk``: from the critical instant (``init`` released after its largest jitter)
    to the next arrival of ``j``, in ``(0, T]``."""
    return period - (init.offset_ns + init.jitter_ns - j.offset_ns) % period


def _ceil(a: int, b: int) -> int:
    return -(-a // b)


class _Group:
    """The higher-priority members of one transaction for one task under analysis, with
    per initiator the phases and the jobs already pending at the critical instant."""

    __slots__ = ("period", "terms")

    def __init__(self, period: int, hp: Sequence[_Sub]) -> None:
        self.period = period
        # per initiator k: [(phi_jk, pending jobs floor((J_j + phi_jk)/T), C_j)]
        self.terms = [[(ph, (j.jitter_ns + ph) // period, j.cost_ns)
                       for j in hp for ph in (_phase(period, k, j),)] for k in hp]

    def load(self, k: int, t: int) -> int:
        """``W_ik(t)`` for the ``k``-th initiator."""
        T = self.period
        return sum((n + max(0, _ceil(t - ph, T))) * c for ph, n, c in self.terms[k])

    def worst(self, t: int) -> int:
        """``W*_i(t) = max_k W_ik(t)`` (0 without higher-priority members)."""
        return max((self.load(k, t) for k in range(len(self.terms))), default=0)


def _fixed_point(start: int, f: Callable[[int], int]) -> int | None:
    """The least fixed point of the non-decreasing ``f`` above ``start`` (which must be
    at most it), or ``None`` after :data:`MAX_ITERATIONS` steps."""
    w = start
    for _ in range(MAX_ITERATIONS):
        nxt = f(w)
        if nxt == w:
            return w
        w = nxt
    return None


def _unroll(ts: TaskSet, groups: Sequence[Transaction], rank: dict[str, int]
            ) -> list[tuple[int, list[_Sub]]]:
    """Each transaction as its members: a process of period ``T`` in a transaction of
    period ``P`` is ``P / T`` members, offsets ``O + m T`` (``m < P / T``)."""
    by = {t.name: t for t in ts.tasks}
    out = []
    for g in groups:
        subs: list[_Sub] = []
        for name in g.tasks:
            t = by[name]
            subs.extend(_Sub(name, t.offset_ns + m * t.period_ns, t.jitter_ns, t.cost_ns,
                             rank[name]) for m in range(g.period_ns // t.period_ns))
        out.append((g.period_ns, subs))
    return out


def _analyse(b: Task, trans: list[tuple[int, list[_Sub]]], rank: dict[str, int]
             ) -> TransactionBound:
    """The bound of ``b``: the worst over its members (one per job phase in its
    transaction; its other members count as higher priority: they include every earlier
    job of ``b`` that can delay this one, which is safe)."""
    rb = rank[b.name]
    cb = b.cost_ns
    if cb == 0:  # no work: done at its release
        return TransactionBound(b.name, b.jitter_ns, None, 0)
    T, own_subs = next((p, subs) for p, subs in trans if any(x.name == b.name for x in subs))
    others = [_Group(p, [x for x in subs if x.rank < rb]) for p, subs in trans
              if subs is not own_subs]
    others = [g for g in others if g.terms]

    def rest(t: int) -> int:
        return sum(g.worst(t) for g in others)

    worst: int | None = None
    initiator = None
    busy = None
    for me in (x for x in own_subs if x.name == b.name):
        mine = [x for x in own_subs if x.rank < rb or (x.name == b.name and x is not me)]
        for c in [*mine, me]:
            # the own transaction's interference with c as initiator
            own = [(ph, (j.jitter_ns + ph) // T, j.cost_ns)
                   for j in mine for ph in (_phase(T, c, j),)]

            def w_own(t: int, own: list[tuple[int, int, int]] = own) -> int:
                return sum((n + max(0, _ceil(t - ph, T))) * cost for ph, n, cost in own)

            phi = _phase(T, c, me)
            before = (me.jitter_ns + phi) // T  # jobs of b pending at the critical instant

            def level(t: int, phi: int = phi, before: int = before,
                      w_own: Callable[[int], int] = w_own) -> int:
                return w_own(t) + rest(t) + (before + max(0, _ceil(t - phi, T))) * cb

            length = _fixed_point(0, level)
            if length is None:
                return TransactionBound(b.name, None)
            p0 = 1 - before
            p_last = _ceil(length - phi, T)
            if p_last - p0 + 1 > MAX_JOBS:
                return TransactionBound(b.name, None)
            w = 0
            for p in range(p0, p_last + 1):
                n = p - p0 + 1

                def job(t: int, n: int = n, w_own: Callable[[int], int] = w_own) -> int:
                    return n * cb + w_own(t) + rest(t)

                w_p = _fixed_point(max(w, n * cb), job)
                if w_p is None:
                    return TransactionBound(b.name, None)
                w = w_p
                r = w - phi - (p - 1) * T
                if worst is None or r > worst:
                    worst, initiator, busy = r, c.name, length
    return TransactionBound(b.name, worst, initiator, busy)


def transaction_responses(ts: TaskSet, grouping: str = "best"
                          ) -> tuple[TransactionBound, ...]:
    """The offset-transaction bound of every task of ``ts`` (declaration order), fixed
    priority in the analysed order, preemptive, independent tasks (module docstring).
    ``grouping``: ``period`` (transactions by period), ``merged``, or ``best``: per task
    the smaller of the two (both are safe)."""
    if not ts.policy.is_fixed_priority:
        raise ValueError("offset transactions are a fixed-priority analysis")
    if grouping not in ("best", "period", "merged"):
        raise ValueError(f"unknown grouping {grouping!r}")
    rank = {ts.tasks[i].name: r for r, i in enumerate(ts.order)}
    by_period = transactions_of(ts, merged=False)
    merged = transactions_of(ts)
    ways = []
    if grouping != "merged":
        ways.append(_unroll(ts, by_period, rank))
    if grouping == "merged" or (grouping == "best" and merged != by_period):
        ways.append(_unroll(ts, merged, rank))
    out = []
    for t in ts.tasks:
        found = [_analyse(t, w, rank) for w in ways]
        bounded = [f for f in found if f.response_ns is not None]
        out.append(min(bounded, key=lambda f: f.response_ns or 0) if bounded else found[0])
    return tuple(out)
