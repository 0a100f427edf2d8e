"""Exact largest parameter for affine execution costs: the engine of the fixed-priority
and EDF breakdowns (:mod:`.breakdown`) and of the EDF sensitivity; the fixed-priority
sensitivity (:mod:`.sensitivity`) instead searches integer wcets against the exact test.

Both breakdown scaling and per-task sensitivity ask for the largest ``lam`` such that the
task set stays schedulable when every job cost becomes ``C_j(lam) = a_j lam + b_j`` with
``a_j >= 0``:

* breakdown (Lehoczky, Sha & Ding 1989): ``a_j = wcet_j``, ``b_j = overhead_j``;
* sensitivity of task ``k``: ``a_k = 1``, ``b_k = overhead_k``, ``a_j = 0``, ``b_j = C_j``.

Fixed priority, one task ``i`` (rank ``r``; ``hp`` = ranks ``< r``).  Job ``q`` of the
level-i busy period meets its deadline iff some ``t`` in ``(q T_i, q T_i + D_i]`` has
``(q+1) C_i + sum_hp ceil(t/T_j) C_j <= t`` (Lehoczky 1990; the least fixed point lies in
that window iff such a ``t`` exists).  The left side is constant between consecutive
multiples of the ``T_j`` and the right side grows, so only the window end and the multiples
``k T_j`` inside the window need testing (the scheduling points of Lehoczky, Sha & Ding
1989, per job).  With costs affine in ``lam`` each point gives
``lam <= g_q(t) = (t - B_q(t)) / A_q(t)``; job ``q`` allows ``lam <= max_t g_q(t)``.
The task allows the minimum of those over the jobs of its busy period and of the level
utilization bound ``sum_level C_j(lam)/T_j <= 1``.  The busy period itself depends on
``lam``; we walk jobs ``q = 0, 1, ...`` keeping the running minimum ``lam_c`` (an upper
bound of the answer) and stop as soon as the busy period at ``lam_c`` provably ends with
job ``q`` (some ``t`` in ``(q T_i, (q+1) T_i]`` has ``f_q(t; lam_c) <= t``).  Because the
busy period is monotone in ``lam`` and every job condition is necessary for every ``q``
(the actual completion of any later job also satisfies its inequality), the result is the
exact supremum, and it is attained (all conditions are non-strict).

EDF (Baruah, Rosier & Howell 1990): ``lam`` is feasible iff ``U(lam) <= 1`` and
``lam A(t) + B(t) <= t`` at every absolute deadline ``t``.  We sweep deadlines in
increasing order, keep the running minimum and stop at the horizon
``L_a(lam_c) = sum_{D_j<T_j} (T_j - D_j) U_j(lam_c) / (1 - U(lam_c))`` (non-decreasing in
``lam``, so it is valid for the answer).  When the answer is exactly the utilization
limit ``U = 1`` and some deadline is constrained, the horizon is the synchronous busy
period at ``U = 1`` (up to the hyperperiod); if that exceeds the point cap we fall back to a
*conservative* answer: the utilization limit times ``1 - 2^-20``, verified exactly, flagged
``exact=False``.
"""

from __future__ import annotations

import enum
import heapq
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from metah_py.analysis._kernel import _LIMIT, _NUMPY_MIN, Demand, _np
from metah_py.analysis.taskset import exact_ratio_sum

__all__ = ["LimitStatus", "ParamLimit", "edf_limit", "fp_level_limit", "fp_level_limit_pruned"]

DEFAULT_MAX_POINTS = 4_000_000
"""Scheduling points one limit computation may visit (about 3 s): past it the answer is
CAP ("not computed"), never a guess. Deadlines beyond the periods near full utilization
(busy periods of many thousand jobs) are what reaches it."""
DEFAULT_MAX_JOBS = 20_000
"""Jobs of one level-i busy period the fixed-priority walk may visit."""
PRUNE_ABOVE_POINTS = 1_000_000
"""Use the reduced scheduling-point set (Bini & Buttazzo 2004) when the plain sweep of a
constrained-deadline level would visit more points than this (very disharmonic periods,
e.g. 1 us next to 10 s). Below it the sweep is the faster exact answer: it visits each
point once with a heap, while the reduced set costs one pass over every interferer per
point (measured, 1,000 processes with periods 1 ms - 1 s: sweep 1.5 s, reduced set in
pure Python 134 s; bench/bench_commands.py). The reduced set's sums are vectorised
(:func:`level_sums`) for the levels that still need it."""
PRUNED_MAX_POINTS = 200_000
VECTOR_ABOVE_POINTS = 20_000
"""Constrained levels with more releases than this get their scheduling-point sums
built with numpy (:func:`_fp_level_limit_points`) instead of one heap step per point
(above :data:`PRUNE_ABOVE_POINTS`: when the reduced point set does not answer)."""
VECTOR_CHUNK = 1 << 20
"""Releases per window of :func:`_fp_level_limit_points` (a few int64 arrays of this
length at a time)."""
VECTOR_MAX_POINTS = 100_000_000
"""Releases :func:`_fp_level_limit_points` may build for one level (tens of seconds at
most; windows it can skip are not counted): past it the sweep decides, up to its cap."""


class LimitStatus(enum.Enum):
    """How a parameter limit was found."""

    BOUNDED = "bounded"
    """Exact finite supremum (attained)."""
    UNBOUNDED = "unbounded"
    """Any ``lam`` works (the scaled costs do not enter any binding constraint)."""
    INFEASIBLE = "infeasible"
    """Even the smallest allowed ``lam`` (``lower``) is not schedulable."""
    CAP = "cap"
    """A point/job cap was reached; no exact answer (callers must be pessimistic)."""


@dataclass(frozen=True, slots=True)
class ParamLimit:
    """Result of one limit computation."""

    status: LimitStatus
    value: Fraction | None
    """The supremum (``None`` unless :attr:`LimitStatus.BOUNDED`)."""
    point_ns: int | None
    """The instant ``t`` (absolute, from the critical instant) that attains the limit, or
    ``None`` when the utilization bound is the limit."""
    job: int | None
    """The job (0-based, in the busy period) whose condition is binding (FP only)."""
    exact: bool = True
    """False when a conservative (smaller than exact) value was returned."""


def _lam_u(a: Sequence[int], b: Sequence[int], periods: Sequence[int]
           ) -> tuple[bool, Fraction | None]:
    """``(possible, limit)`` from ``sum (a_j lam + b_j)/T_j <= 1``; limit None = +inf."""
    ua = exact_ratio_sum(list(zip(a, periods, strict=True)))
    ub = exact_ratio_sum(list(zip(b, periods, strict=True)))
    if ua == 0:
        return ub <= 1, None
    return True, (1 - ub) / ua


def fp_level_limit(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
                   deadline: int, rank: int, *, cap: Fraction | None = None,
                   lower: Fraction = Fraction(0), max_points: int = DEFAULT_MAX_POINTS,
                   max_jobs: int = DEFAULT_MAX_JOBS,
                   prune_above: int = PRUNE_ABOVE_POINTS,
                   vector_above: int = VECTOR_ABOVE_POINTS,
                   vector_chunk: int | None = None) -> ParamLimit:
    """Largest ``lam`` for which the task at ``rank`` meets its deadline (see module doc).

    ``a``, ``b``, ``periods`` are in priority order (index = rank).  ``cap``, if given, is
    an upper bound the caller already knows (the result is ``min(exact, cap)``, reported
    as BOUNDED with ``point_ns=None`` when the cap binds); it prunes work.  A limit below
    ``lower`` is reported INFEASIBLE.

    Constrained levels whose sweep would visit more than ``prune_above`` points use the
    reduced point set (:func:`fp_level_limit_pruned`) when its premise is verified at the
    answer; those with more than ``vector_above`` releases (and big ones the reduced set
    does not answer) the same points as the sweep, with the sums built in windows of
    about ``vector_chunk`` releases (:func:`_fp_level_limit_points`); otherwise (and always
    when those do not apply) the exact sweep.  The result is the sweep's in every case.
    """
    if a[rank] == 0 and b[rank] == 0:
        # the job has no work: it completes at release whatever lam is
        return ParamLimit(LimitStatus.UNBOUNDED, None, None, None)
    res = None
    if deadline <= periods[rank] and a[rank] > 0:
        hp = [j for j in range(rank) if a[j] or b[j]]
        releases = sum(-(-deadline // periods[j]) for j in hp)
        if releases > prune_above:
            res = fp_level_limit_pruned(a, b, periods, deadline, rank, cap=cap, lower=lower)
            if res is not None and not _pruned_is_exact(res, a, b, periods, rank, cap,
                                                            lower):
                res = None  # premise not verified: the points decide
        if res is None and releases > vector_above:
            res = _fp_level_limit_points(a, b, periods, deadline, rank, hp, cap, lower,
                                         vector_chunk)
    if res is None:
        res = _fp_level_limit(a, b, periods, deadline, rank, cap, lower, max_points, max_jobs)
    if res.status is LimitStatus.INFEASIBLE and b[rank] == 0 and lower <= 0:
        # lam = 0 gives the task cost 0, which is trivially schedulable
        return ParamLimit(LimitStatus.BOUNDED, Fraction(0), None, None)
    return res


def _fp_level_limit_points(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
                           deadline: int, r: int, hp: Sequence[int], cap: Fraction | None,
                           lower: Fraction, chunk: int | None = None,
                           max_points: int | None = None) -> ParamLimit | None:
    """The sweep's answer for a constrained level (``D_r <= T_r``, ``a_r > 0``: the first
    job decides, and meeting its deadline implies a level utilization ``<= 1``), over
    the same scheduling points (every release before ``D_r``, and ``D_r``), with ``A(t)``
    and ``B(t)`` built with numpy ``int64`` (only when every sum provably fits) instead of
    one heap step per point: for a 1,000-task level with ~150,000 points ~1 s -> ~0.1 s.

    The points are taken in windows of time holding about ``chunk`` releases each
    (:data:`VECTOR_CHUNK`), from the last window to the first, so a level of tens of
    millions of releases (a period ratio of ``10^6``: 1 us next to 1 s) needs neither
    the memory of all of them nor a Python step per point. Each window starts from the
    sums of the releases before it (``A(s) = a_r + sum_j ceil(s / T_j) a_j``), and is
    skipped when even ``(e - B(s)) / A(s)`` (its end over its starting sums: ``A`` and
    ``B`` only grow) cannot beat the best value found so far; the walk stops as soon as
    that best value reaches the bound ``min(lam_u, cap)``, the answer then. Within a
    window the candidates for its largest ``(t - B) / A`` are the points of largest
    ``floor((t - B) 2^S / A)`` (``int64``; non-decreasing in the exact value), compared
    exactly. Ties and the utilization bound are treated as the sweep treats them (same
    value, point and job: the first point attaining the maximum).

    ``None`` when numpy is missing, a sum might not fit, or more than ``max_points``
    releases (:data:`VECTOR_MAX_POINTS`) would have to be built (the caller sweeps)."""
    if _np is None or not hp:
        return None
    chunk = VECTOR_CHUNK if chunk is None else max(1, chunk)
    max_points = VECTOR_MAX_POINTS if max_points is None else max_points
    counts = [-(-deadline // periods[j]) for j in hp]
    bound = max(a[r] + sum(c * a[j] for c, j in zip(counts, hp, strict=True)),
                b[r] + sum(c * b[j] for c, j in zip(counts, hp, strict=True)), deadline)
    if bound >= _LIMIT // 2:
        return None
    ok, lam_u = _lam_u(a[: r + 1], b[: r + 1], periods[: r + 1])
    if not ok or (lam_u is not None and lam_u < lower):
        return ParamLimit(LimitStatus.INFEASIBLE, None, None, None)
    # running bound as (num, den), den 0 = +inf: min(lam_u, cap), as the sweep starts
    if lam_u is None:
        cn, cd = 1, 0
    else:
        cn, cd = lam_u.numerator, lam_u.denominator
    if cap is not None and (cd == 0 or cap.numerator * cd < cn * cap.denominator):
        cn, cd = cap.numerator, cap.denominator
    tp = _np.array([periods[j] for j in hp], dtype=_np.int64)
    ta = _np.array([a[j] for j in hp], dtype=_np.int64)
    tb = _np.array([b[j] for j in hp], dtype=_np.int64)
    shift = max(0, 61 - deadline.bit_length())  # (t - B) 2^S fits: |t - B| <= bound
    shift = min(shift, max(0, 61 - bound.bit_length()))
    total = sum(counts)
    windows = max(1, -(-total // chunk))
    edges = [deadline * i // windows for i in range(windows + 1)]
    bn, bd, best_t = 0, 1, None  # the first point of largest (t - B) / A
    built = 0
    for w in range(windows - 1, -1, -1):
        s, e = edges[w], edges[w + 1]
        last = w == windows - 1
        if s == e and not last:
            continue
        if best_t is not None and cd != 0 and not _gt(cn, cd, bn, bd):
            break  # the bound binds: no point can lower the answer below it
        first = -(-s // tp)  # releases before s, per interferer
        a0 = a[r] + int(first @ ta)
        b0 = b[r] + int(first @ tb)
        if best_t is not None and _gt(bn, bd, max(e - b0, 0), a0):
            continue  # no point of [s, e] can reach the best value
        stop = -(-e // tp)  # releases before e (e <= D: at most the counts)
        cnt = stop - first
        n_rel = int(cnt.sum())
        built += n_rel
        if built > max_points:
            return None
        if n_rel:
            offs = _np.repeat(_np.cumsum(cnt) - cnt, cnt)
            times = (_np.repeat(first, cnt) + _np.arange(n_rel, dtype=_np.int64) - offs
                     ) * _np.repeat(tp, cnt)
            order = _np.argsort(times, kind="stable")
            times = times[order]
            wa = _np.repeat(ta, cnt)[order]
            wb = _np.repeat(tb, cnt)[order]
        else:
            times = wa = wb = _np.zeros(0, dtype=_np.int64)
        zero = _np.zeros(1, dtype=_np.int64)
        sum_a = _np.concatenate((zero, _np.cumsum(wa)))
        sum_b = _np.concatenate((zero, _np.cumsum(wb)))
        points = times[times > 0]
        if last:
            points = _np.append(points, _np.int64(deadline))  # sorted: every time < D
        if points.size == 0:
            continue
        points = points[_np.concatenate((points[1:] != points[:-1], [True]))]
        before = _np.searchsorted(times, points, side="left")  # releases before t
        big_a = sum_a[before] + a0
        big_b = sum_b[before] + b0
        num = points - big_b
        key = num * _np.int64(1 << shift) // big_a  # floor: non-decreasing in (t - B) / A
        cand = _np.flatnonzero(key == key.max())
        wn, wd, wt = 0, 1, None
        for t, ga, gn in zip(points[cand].tolist(), big_a[cand].tolist(),
                             num[cand].tolist(), strict=True):
            if wt is None or gn * wd > wn * ga:
                wn, wd, wt = gn, ga, t
        # this window's points come before every point seen so far: a tie moves back
        if best_t is None or not _gt(bn, bd, wn, wd):
            bn, bd, best_t = wn, wd, wt
    src_t: int | None = None
    src_q: int | None = None
    if best_t is not None and _gt(cn, cd, bn, bd):
        cn, cd, src_t, src_q = bn, bd, best_t, 0
    if cd != 0 and cn * lower.denominator < lower.numerator * cd:
        return ParamLimit(LimitStatus.INFEASIBLE, None, src_t, src_q)
    if cd == 0:
        return None  # unbounded so far: the sweep's busy-window logic decides
    return ParamLimit(LimitStatus.BOUNDED, Fraction(cn, cd), src_t, src_q)


def _fp_level_limit(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
                    deadline: int, rank: int, cap: Fraction | None, lower: Fraction,
                    max_points: int, max_jobs: int) -> ParamLimit:
    r = rank
    ai, bi, ti = a[r], b[r], periods[r]
    hp = [j for j in range(r) if a[j] or b[j]]
    ok, lam_u = _lam_u(a[: r + 1], b[: r + 1], periods[: r + 1])
    if not ok or (lam_u is not None and lam_u < lower):
        return ParamLimit(LimitStatus.INFEASIBLE, None, None, None)
    # Current upper bound lam_c as (num, den); den == 0 means +inf.
    src_t: int | None = None
    src_q: int | None = None
    if lam_u is None:
        cn, cd = 1, 0
    else:
        cn, cd = lam_u.numerator, lam_u.denominator
    if cap is not None and (cd == 0 or cap.numerator * cd < cn * cap.denominator):
        cn, cd = cap.numerator, cap.denominator
    points = 0
    q = 0
    while True:
        start = q * ti
        end_d = start + deadline
        end_b = start + ti
        end = max(end_d, end_b)
        big_a = (q + 1) * ai
        big_b = (q + 1) * bi
        heap: list[tuple[int, int]] = []
        for j in hp:
            n = start // periods[j] + 1
            big_a += n * a[j]
            big_b += n * b[j]
            heap.append((n * periods[j], j))
        heapq.heapify(heap)
        # best over the deadline window / the busy window, as (num, den); den 0 = +inf
        dn, dd, d_set = 0, 1, False
        bn, bd, b_set = 0, 1, False
        dt = 0
        last = start
        while True:
            t = heap[0][0] if heap else end
            if last < end_d < t:
                t = end_d
            if last < end_b < t:
                t = end_b
            if t > end:
                t = end
            points += 1
            if points > max_points:
                return ParamLimit(LimitStatus.CAP, None, None, None)
            # value g(t) = (t - B)/A
            if big_a == 0:
                if big_b <= t:
                    gn, gd = 1, 0
                else:
                    gn, gd = -1, -1  # -inf marker
            else:
                gn, gd = t - big_b, big_a
            if gd >= 0:
                if t <= end_d and (not d_set or _gt(gn, gd, dn, dd)):
                    dn, dd, d_set, dt = gn, gd, True, t
                if t <= end_b and (not b_set or _gt(gn, gd, bn, bd)):
                    bn, bd, b_set = gn, gd, True
            last = t
            if t >= end:
                break
            if t >= end_d and end_d <= end_b:
                # constrained window done: best_b >= best_d >= the new lam_c
                break
            if d_set and not _gt(cn, cd, dn, dd) and (
                    t >= end_b or (b_set and not _gt(cn, cd, bn, bd))):
                # this job can no longer lower lam_c and its busy window is settled
                break
            while heap and heap[0][0] == t:
                _, j = heapq.heappop(heap)
                big_a += a[j]
                big_b += b[j]
                heapq.heappush(heap, (t + periods[j], j))
        if not d_set:
            return ParamLimit(LimitStatus.INFEASIBLE, None, None, q)
        if _gt(cn, cd, dn, dd):
            cn, cd, src_t, src_q = dn, dd, dt, q
        if cd != 0 and cn * lower.denominator < lower.numerator * cd:
            return ParamLimit(LimitStatus.INFEASIBLE, None, src_t, src_q)
        if cd == 0:
            # unconstrained so far; lam_u is None here too: any lam keeps the level
            # bounded only if the busy window closes regardless of lam.
            if b_set and bd == 0:
                return ParamLimit(LimitStatus.UNBOUNDED, None, None, None)
        elif b_set and not _gt(cn, cd, bn, bd):
            return ParamLimit(LimitStatus.BOUNDED, Fraction(cn, cd), src_t, src_q)
        q += 1
        if q >= max_jobs:
            return ParamLimit(LimitStatus.CAP, None, None, None)


def fp_level_limit_pruned(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
                          deadline: int, rank: int, *, cap: Fraction | None = None,
                          lower: Fraction = Fraction(0),
                          max_points: int = PRUNED_MAX_POINTS) -> ParamLimit | None:
    """:func:`fp_level_limit` for a constrained deadline (``D_i <= T_i``, ``a_i > 0``) over
    the reduced scheduling-point set of Bini & Buttazzo (2004), "Schedulability analysis
    of periodic fixed priority systems", IEEE Trans. Computers 53(11):
    ``P_0(t) = {t}``, ``P_j(t) = P_{j-1}(floor(t/T_j) T_j) + P_{j-1}(t)``, over the
    higher-priority tasks. Their theorem: the task is schedulable iff
    ``W_i(t) <= t`` for some ``t`` in ``P_{i-1}(D_i)``, whatever the costs; with costs
    ``a_j lam + b_j`` each point gives ``lam <= (t - B(t)) / A(t)``, so the limit is the
    maximum of that over the set (exact; it is the approach of Bini, Di Natale & Buttazzo
    2006 for sensitivity). With ``D_i <= T_i`` the first job after the critical instant
    is the worst, and meeting its deadline closes the busy period.

    Returns ``None`` when the set would exceed ``max_points`` (use the sweep instead).
    """
    r = rank
    hp = [j for j in range(r) if a[j] or b[j]]
    points = _reduced_points(periods, hp, deadline, max_points)
    if points is None:
        return None
    best, best_t = _best_point(sorted(p for p in points if p > 0), a, b, periods, r, hp)
    if best is None or best[0] < 0:
        return ParamLimit(LimitStatus.INFEASIBLE, None, best_t, 0)
    value = Fraction(best[0], best[1])
    if cap is not None and cap < value:
        return ParamLimit(LimitStatus.BOUNDED, cap, None, None)
    if value < lower:
        return ParamLimit(LimitStatus.INFEASIBLE, None, best_t, 0)
    return ParamLimit(LimitStatus.BOUNDED, value, best_t, 0)


def _reduced_points(periods: Sequence[int], hp: Sequence[int], t: int,
                    max_points: int) -> set[int] | None:
    """``P_{i-1}(t)`` of Bini & Buttazzo (2004) over the interferers ``hp`` (priority
    order), or ``None`` past ``max_points``."""
    if _np is not None and len(hp) >= _NUMPY_MIN and 0 < t < _LIMIT:
        arr = _np.array([t], dtype=_np.int64)
        for j in reversed(hp):
            tj = periods[j]
            arr = _np.union1d(arr, arr // tj * tj)
            if arr.size > max_points:
                return None
        return {int(x) for x in arr}
    points = {t}
    for j in reversed(hp):  # lowest-priority interferer first, as in the recursion
        tj = periods[j]
        points |= {p // tj * tj for p in points}
        if len(points) > max_points:
            return None
    return points


_CHUNK = 4096  # points per block of the vectorised sums (block x interferers int64)


def level_sums(points: Sequence[int], a: Sequence[int], b: Sequence[int],
               periods: Sequence[int], r: int, hp: Sequence[int],
               use_numpy: bool | None = None) -> tuple[list[int], list[int]]:
    """``A(t) = a_r + sum_j ceil(t/T_j) a_j`` and ``B(t)`` likewise, for every ``t`` of
    ``points`` (over the interferers ``hp``): exact integers. With numpy (many
    interferers, and every sum provably below ``2^62``) in ``int64`` blocks, else with
    Python integers; the two paths agree exactly (``tests/analysis``)."""
    if not points:
        return [], []
    if use_numpy is None:
        use_numpy = _np is not None and len(hp) >= _NUMPY_MIN
    if use_numpy and _np is not None:
        t_max = max(points)
        bound_a = a[r] + sum((t_max // periods[j] + 1) * a[j] for j in hp)
        bound_b = b[r] + sum((t_max // periods[j] + 1) * b[j] for j in hp)
        if max(bound_a, bound_b, t_max) < _LIMIT:
            tp = _np.array([periods[j] for j in hp], dtype=_np.int64)
            ta = _np.array([a[j] for j in hp], dtype=_np.int64)
            tb = _np.array([b[j] for j in hp], dtype=_np.int64)
            out_a: list[int] = []
            out_b: list[int] = []
            for k in range(0, len(points), _CHUNK):
                pts = _np.array(points[k:k + _CHUNK], dtype=_np.int64)[:, None]
                n = -(-pts // tp)  # ceil, exact in int64
                out_a += (n @ ta + a[r]).tolist()
                out_b += (n @ tb + b[r]).tolist()
            return out_a, out_b
    big_as, big_bs = [], []
    for t in points:
        big_a, big_b = a[r], b[r]
        for j in hp:
            n = -(-t // periods[j])
            big_a += n * a[j]
            big_b += n * b[j]
        big_as.append(big_a)
        big_bs.append(big_b)
    return big_as, big_bs


def _best_point(points: Sequence[int], a: Sequence[int], b: Sequence[int],
                periods: Sequence[int], r: int, hp: Sequence[int]
                ) -> tuple[tuple[int, int] | None, int | None]:
    """The largest ``(t - B(t)) / A(t)`` over ``points`` (sorted), as ``(num, den)``,
    and the first point that attains it (``A(t) > 0`` when ``a_r > 0``)."""
    big_as, big_bs = level_sums(points, a, b, periods, r, hp)
    best: tuple[int, int] | None = None  # (num, den) with den > 0
    best_t: int | None = None
    for t, big_a, big_b in zip(points, big_as, big_bs, strict=True):
        gn, gd = t - big_b, big_a
        if best is None or gn * best[1] > best[0] * gd:
            best, best_t = (gn, gd), t
    return best, best_t


def _pruned_is_exact(res: ParamLimit, a: Sequence[int], b: Sequence[int],
                     periods: Sequence[int], rank: int, cap: Fraction | None,
                     lower: Fraction, max_points: int = PRUNED_MAX_POINTS) -> bool:
    """Is the reduced-point answer ``res`` the exact (sweep) answer?

    The reduced set is a subset of the scheduling points, so its limit ``v`` is never
    above the exact one; it equals it when every higher-priority level ``j`` completes
    its first job within its period (``W_j(t) <= t`` for some ``t <= T_j``) for ``lam``
    just above ``v``: that is Bini & Buttazzo's premise (their theorem characterises a
    task set whose higher-priority tasks are schedulable with ``D <= T``). We verify it
    with a *strict* witness ``W_j(t; v) < t`` at a reduced point of level ``j`` (a
    reduced point is a scheduling point, so a witness there is a witness; strictness
    carries it to ``lam`` slightly above ``v``). When the premise fails at ``v`` the
    exact limit may be larger (``tests/analysis/test_pruned_points.py`` has such a
    level), and the caller sweeps instead. An INFEASIBLE answer (the reduced test fails
    at ``lower``) is exact when the premise holds at ``lower`` itself (non-strict).
    """
    if res.status is LimitStatus.BOUNDED and res.point_ns is None and cap is not None:
        return True  # the caller's cap binds below the reduced limit, hence below the exact one
    if res.status is LimitStatus.BOUNDED and res.value is not None:
        num, den, strict = res.value.numerator, res.value.denominator, True
    elif res.status is LimitStatus.INFEASIBLE:
        num, den, strict = lower.numerator, lower.denominator, False
    else:
        return False
    hp = [j for j in range(rank) if a[j] or b[j]]
    budget = max_points
    for k, j in enumerate(hp):
        above = hp[:k]
        points = _reduced_points(periods, above, periods[j], budget)
        if points is None:
            return False
        budget -= len(points)
        witness = False
        pts = sorted(points)
        big_as, big_bs = level_sums(pts, a, b, periods, j, above)
        for t, big_a, big_b in zip(pts, big_as, big_bs, strict=True):
            demand, supply = big_a * num + big_b * den, t * den
            if demand < supply or (not strict and demand == supply):
                witness = True
                break
        if not witness:
            return False
    return True


def _gt(an: int, ad: int, bn: int, bd: int) -> bool:
    """``an/ad > bn/bd`` where a den of 0 means +inf (numerators positive then)."""
    if ad == 0:
        return bd != 0
    if bd == 0:
        return False
    return an * bd > bn * ad


def edf_limit(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
              deadlines: Sequence[int], *, lower: Fraction = Fraction(0),
              max_points: int = DEFAULT_MAX_POINTS,
              saturated_points: int = 200_000, busy_iterations: int = 100_000
              ) -> ParamLimit:
    """Largest ``lam`` for which EDF stays feasible with costs ``a_j lam + b_j``.

    ``saturated_points`` bounds the sweep while the running minimum is still the
    utilization limit (``U = 1``, no finite ``L_a``) and the busy period at ``U = 1`` could
    not be computed within ``busy_iterations``; past it the conservative fallback of the
    module docstring is used.
    """
    n = len(periods)
    ok, lam_u = _lam_u(a, b, periods)
    if not ok or (lam_u is not None and lam_u < lower):
        return ParamLimit(LimitStatus.INFEASIBLE, None, None, None)
    constrained = [j for j in range(n) if deadlines[j] < periods[j] and (a[j] or b[j])]
    if not constrained:
        # dbf_j(t) <= U_j t for every task: U <= 1 is exact (Baruah et al. 1990).
        if lam_u is None:
            return ParamLimit(LimitStatus.UNBOUNDED, None, None, None)
        return ParamLimit(LimitStatus.BOUNDED, lam_u, None, None)
    res, reached = _edf_sweep(a, b, periods, deadlines, constrained, lam_u, max_points,
                              saturated_points, busy_iterations)
    if res.status is not LimitStatus.CAP or lam_u is None or reached <= 0:
        return _check_lower(res, lower)
    # Conservative fallback.  All deadlines <= reached allow lam >= lam_u.  Choose
    # lam' = lam_u (1 - eps) with L_a(lam') <= reached: then lam' is feasible.
    # L_a(lam') <= N(lam_u) / (1 - U(lam')) and 1 - U(lam') = eps lam_u A_U.
    ua = exact_ratio_sum(list(zip(a, periods, strict=True)))
    n_u = sum((Fraction((periods[j] - deadlines[j]) * (a[j] * lam_u + b[j]), periods[j])
               for j in constrained), Fraction(0))
    eps = n_u / (reached * lam_u * ua)
    if eps >= 1:
        return res
    return _check_lower(ParamLimit(LimitStatus.BOUNDED, lam_u * (1 - eps), None, None,
                                   exact=False), lower)


def _check_lower(res: ParamLimit, lower: Fraction) -> ParamLimit:
    if res.status is LimitStatus.BOUNDED and res.value is not None and res.value < lower:
        return ParamLimit(LimitStatus.INFEASIBLE, None, res.point_ns, None)
    return res


def _edf_sweep(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
               deadlines: Sequence[int], constrained: Sequence[int], lam_start: Fraction | None,
               max_points: int, saturated_points: int, busy_iterations: int
               ) -> tuple[ParamLimit, int]:
    """Sweep deadlines with running minimum starting at ``lam_start`` (None = +inf).

    Returns the limit and the last deadline fully processed.
    """
    n = len(periods)
    if lam_start is None:
        cn, cd = 1, 0
    else:
        cn, cd = lam_start.numerator, lam_start.denominator
    src_t: int | None = None
    heap = [(deadlines[j], j) for j in range(n) if a[j] or b[j]]
    heapq.heapify(heap)
    big_a = big_b = 0
    horizon = _edf_horizon(a, b, periods, deadlines, constrained, cn, cd)
    if horizon is None:
        horizon = _edf_busy_period(a, b, periods, cn, cd, busy_iterations)
    points = 0
    reached = 0
    while heap:
        t = heap[0][0]
        if horizon is not None and t > horizon:
            break
        points += 1
        if points > max_points or (horizon is None and points > saturated_points):
            return ParamLimit(LimitStatus.CAP, None, None, None), reached
        while heap and heap[0][0] == t:
            _, j = heapq.heappop(heap)
            big_a += a[j]
            big_b += b[j]
            heapq.heappush(heap, (t + periods[j], j))
        reached = t
        if big_a == 0:
            if big_b > t:
                return ParamLimit(LimitStatus.INFEASIBLE, None, t, None), reached
            continue
        gn, gd = t - big_b, big_a
        if _gt(cn, cd, gn, gd):
            cn, cd, src_t = gn, gd, t
            if cn < 0:
                return ParamLimit(LimitStatus.INFEASIBLE, None, t, None), reached
            horizon = _edf_horizon(a, b, periods, deadlines, constrained, cn, cd)
            if horizon is None:
                horizon = _edf_busy_period(a, b, periods, cn, cd, busy_iterations)
    if cd == 0:
        return ParamLimit(LimitStatus.UNBOUNDED, None, None, None), reached
    return ParamLimit(LimitStatus.BOUNDED, Fraction(cn, cd), src_t, None), reached


def _edf_horizon(a: Sequence[int], b: Sequence[int], periods: Sequence[int],
                 deadlines: Sequence[int], constrained: Sequence[int], cn: int, cd: int
                 ) -> int | None:
    """``L_a(lam)`` for ``lam = cn/cd`` (``None`` if ``U(lam) >= 1`` or lam infinite)."""
    if cd == 0:
        return None
    lam = Fraction(cn, cd)
    u = lam * exact_ratio_sum(list(zip(a, periods, strict=True))) + exact_ratio_sum(
        list(zip(b, periods, strict=True)))
    if u >= 1:
        return None
    num = sum((Fraction((periods[j] - deadlines[j]) * (a[j] * lam + b[j]), periods[j])
               for j in constrained), Fraction(0))
    return int(num / (1 - u)) + 1


def _edf_busy_period(a: Sequence[int], b: Sequence[int], periods: Sequence[int], cn: int,
                     cd: int, max_iterations: int = 100_000) -> int | None:
    """Synchronous busy period at ``lam = cn/cd`` rounded up to ns (``None``: cap/infinite).

    Used when ``U(lam) = 1``: a demand violation, if any, lies within the busy period
    (Spuri 1996), which is then at most the hyperperiod.
    """
    if cd == 0:
        return None
    demand = Demand([(p * cd, aj * cn + bj * cd) for p, aj, bj in zip(periods, a, b,
                                                                      strict=True)])
    n = len(periods)
    w = demand.cost_sum(n)
    if w <= 0:
        return 0
    r = demand.fixed_point(w, 0, n, None, max_iterations)
    if r is None or r < 0:
        return None
    return -(-r // cd)
