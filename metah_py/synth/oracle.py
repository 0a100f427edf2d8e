"""The judge: the exact analysis of one proposal, and what the search learns from it.

A proposal (a Z3 model) is turned into the determined model that ``-o`` would write
(:func:`~metah_py.synth.determine.determine`), whose task sets are built by the
analysis' own wiring (:func:`~metah_py.analysis.system.mode_tasksets`) and judged by the
exact tests (response-time analysis, the EDF demand test, the flow and queue analyses of
:func:`~metah_py.analysis.system.analyse_system`). Before judging, the oracle checks that
the costs, presence and priority order Z3 reasoned with are those of the task sets: any
difference is a bug and raises :class:`Disagreement`.

What it learns:

* **cuts** (tracked, so that an infeasibility can be explained): unschedulability cores
  (:mod:`metah_py.synth.cores`) and, for flow latencies and queues, the exclusion of the
  exact timing of the processes involved;
* **lemmas** (facts about response times, untracked): the exact response of a process
  given what determines it, and (fixed priority) a lower bound over the box of
  assignments with at least as much interference.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import z3

from metah_py.analysis.dataflow import FlowReport
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.edf_response import edf_response_times
from metah_py.analysis.rta import ResponseStatus, response_times
from metah_py.analysis.system import AnalysisConfig, analyse_system, mode_tasksets
from metah_py.analysis.taskset import Policy, TaskSet
from metah_py.diagnostics import Span
from metah_py.lang.times import format_time
from metah_py.model import PortKind, System, Timing
from metah_py.synth.budget import ORACLE_UNITS, Budget
from metah_py.synth.cores import Core, edf_core, fp_core, opa_core
from metah_py.synth.determine import Assignment, determine
from metah_py.synth.encode import Encoding
from metah_py.synth.flowcuts import Box, FlowShape, age_bound, excluded_divisors, reaction_bound
from metah_py.synth.inner import Inner, Query
from metah_py.synth.problem import Problem, cond_holds

__all__ = ["Check", "Cut", "Disagreement", "Oracle"]


class Disagreement(AssertionError):
    """The encoding and the exact analysis disagree: a bug in metah-py."""


@dataclass(frozen=True, slots=True)
class Cut:
    """A learnt exclusion, in source terms for explanations."""

    tag: str
    expr: Any
    kind: str
    """``processor``, ``any-order``, ``flow`` or ``queue``."""
    text: str
    span: Span
    core: Core | None = None
    box: dict[str, tuple[int, int]] | None = None
    """For no-goods: the period intervals it covers."""


@dataclass
class Check:
    ok: bool
    assignment: Assignment
    system: System
    cuts: list[Cut] = field(default_factory=list)
    lemmas: list[Any] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    responses: dict[tuple[str, str], int | None] = field(default_factory=dict)
    inner_model: Any = None
    """The parameter sub-problem's model (parameter values) when it holds."""
    undecided: bool = False
    """Z3 could not decide the parameter sub-problem (non-linear integer steps)."""


class Oracle:
    def __init__(self, prob: Problem, enc: Encoding) -> None:
        self.prob = prob
        self.enc = enc
        self.implicit = {p for p in prob.members if prob.explicit_deadline(p) is None}
        app = prob.app
        self.full = bool(prob.latency_flows) or any(
            (port := prob.procs[c.dst_process].port(c.dst_port)) is not None
            and port.kind is PortKind.EVENT_DATA
            for c in app.connections if c.dst_process in prob.procs)
        self.inner = Inner(prob)
        self.inner_extra: list[Any] = []
        """Conditions every later proposal's parameters must meet (a pinned optimum)."""
        self.budget = Budget()
        """What the judgements may spend (the search's budget; shared with the
        sub-problem)."""
        self.used_responses: set[str] | None = None
        """Processes whose response time matters (``None``: all, for max-slack)."""
        self.seen_lemmas: set[str] = set()
        self.cut_count = 0
        self.checks = 0
        self.max_cuts_per_cpu = 16
        """Cores per refuted processor and proposal (more cuts per round measured faster:
        20 processes, 9.6 s with 16 against 24 s with 1)."""

    def use(self, budget: Budget) -> Budget:
        """Judge (and solve sub-problems) within ``budget`` from now on; the previous
        budget is returned."""
        old = self.budget
        self.budget = self.inner.budget = budget
        return old

    # --- proposal -> assignment -------------------------------------------------------

    def assignment(self, model: Any) -> Assignment:
        enc, prob = self.enc, self.prob
        options = enc.options_of(model)
        periods = enc.periods_of(model)
        free = {p: periods[p] for p in prob.free_period if prob.is_present(p, options)}
        return Assignment(periods=free, priorities=enc.priorities_of(model),
                          options=options)

    # --- the judgement ------------------------------------------------------------------

    def check(self, model: Any, a: Assignment | None = None) -> Check:
        """Judge the proposal ``model`` (or the explicit assignment ``a``)."""
        self.checks += 1
        prob, enc = self.prob, self.enc
        self.budget.charge(ORACLE_UNITS * max(1, len(prob.members)))
        if a is None:
            a = self.assignment(model)
        sysd = determine(prob.system, prob.app.name, a)
        app_d = next(x for x in sysd.applications if x.name == prob.app.name)
        res = Check(True, a, sysd)
        periods = {p: (a.periods.get(p) or prob.fixed_period(p) or 0) for p in prob.members}
        for mode in prob.modes:
            sets = mode_tasksets(sysd, app_d, mode)
            self._consistent(model, mode.name, sets, a, periods)
            for cpu, (ts, _) in sets.items():
                self._processor(model, mode.name, cpu, ts, res)
        if res.ok and self.full:
            self._requirements(model, res)
        if enc.with_responses:
            self._response_consistency(model, res)
        if res.ok and self.inner.active:
            self._inner(res, periods)
        return res

    # --- the parameter sub-problem ------------------------------------------------------

    def query(self, res: Check, periods: dict[str, int],
              intervals: dict[str, tuple[int, int]] | None = None) -> Query:
        return Query(periods, res.assignment.options, res.responses, intervals)

    def _inner(self, res: Check, periods: dict[str, int]) -> None:
        r, model = self.inner.check(self.query(res, periods), self.inner_extra)
        if r == z3.sat:
            res.inner_model = model
            return
        res.ok = False
        if r != z3.unsat:
            res.undecided = True
            res.failures.append("the parameter constraints could not be decided")
            return
        res.failures.append("the parameter constraints cannot hold")
        res.cuts.append(self.nogood(res, periods, self.inner_extra, "constraints"))

    def nogood(self, res: Check, periods: dict[str, int], extra: list[Any], kind: str) -> Cut:
        """Exclude the proposal's values of what the constraints use, each free period
        widened to the largest interval over which the sub-problem (with ``extra``) is
        proved unsatisfiable."""
        prob, enc, inner = self.prob, self.enc, self.inner
        used = sorted(p for p in inner.periods_used()
                      if prob.is_present(p, res.assignment.options))
        box: dict[str, tuple[int, int]] = {}

        def hopeless(b: dict[str, tuple[int, int]]) -> bool:
            r, _ = inner.check(self.query(res, periods, b), extra)
            return bool(r == z3.unsat)

        for p in used:
            dom = prob.period_domain(p)
            if dom is None:
                continue
            cur = periods[p]
            vals = list(dom.enumerate()) if dom.finite else None
            lo_lim = dom.minimum
            hi_lim = dom.maximum
            hi = self._widen(_interval(hopeless, box, p, cur, None), cur, hi_lim, vals)
            lo = self._widen(_interval(hopeless, box, p, None, hi), cur, lo_lim, vals,
                             down=True)
            box[p] = (lo, hi)
        conj: list[Any] = []
        for p in used:
            if p in box:
                conj += [enc.T[p] >= box[p][0], enc.T[p] <= box[p][1]]
            else:
                conj.append(enc.T[p] == periods[p])
        for p in sorted(inner.responses_used()):
            for m in prob.modes:
                if (p, m.name) in res.responses:
                    rv = res.responses[(p, m.name)]
                    r, inf = enc.R[(p, m.name)], enc.inf[(p, m.name)]
                    conj.append(inf if rv is None else z3.And(z3.Not(inf), r == rv))
        conj += [enc.sel[(c, o)] for c, o in res.assignment.options.items()]
        self.cut_count += 1
        shown = ", ".join(
            f"{p}.period in {format_time(box[p][0])} .. {format_time(box[p][1])}" if p in box
            else f"{p}.period = {format_time(periods[p])}" for p in used) or "always"
        names = ", ".join(c.name for c in prob.inner)
        text = (f"constraints {names} (with the parameters' bounds) cannot hold when {shown}"
                if kind == "constraints" else
                f"no parameter value beats the best one found when {shown}")
        span = prob.inner[0].span if prob.inner else prob.app.span
        return Cut(f"cut:{self.cut_count}", z3.Not(z3.And(conj)) if conj else z3.BoolVal(False),
                   kind, text, span, box=box)

    @staticmethod
    def _widen(ok: Callable[[int], bool], cur: int, limit: int, vals: list[int] | None,
               *, down: bool = False) -> int:
        """The farthest bound from ``cur`` towards ``limit`` for which ``ok`` holds
        (monotone: a wider interval is harder)."""
        if vals is not None:
            cands = sorted((v for v in vals if (v < cur if down else v > cur)),
                           reverse=down)
            lo, hi = -1, len(cands) - 1
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if ok(cands[mid]):
                    lo = mid
                else:
                    hi = mid - 1
            return cur if lo < 0 else cands[lo]
        good, bad = cur, None
        if ok(limit):
            return limit
        bad = limit
        while abs(bad - good) > 1:
            mid = (good + bad) // 2
            if ok(mid):
                good = mid
            else:
                bad = mid
        return good

    def _consistent(self, model: Any, mode: str, sets: dict[str, tuple[TaskSet, Any]],
                    a: Assignment, periods: dict[str, int]) -> None:
        prob, enc = self.prob, self.enc
        for cpu in prob.cpu_names():
            expect = [p for p in prob.on_cpu(cpu, mode)
                      if cond_holds(prob.presence[(p, mode)], a.options)]
            got = [t.name for t in sets[cpu][0].tasks] if cpu in sets else []
            if sorted(expect) != sorted(got):
                raise Disagreement(f"mode {mode}, processor {cpu}: the encoding expects "
                                   f"{expect} active, the analysis builds {got}")
        for cpu, (ts, _) in sets.items():
            for t in ts.tasks:
                want = prob.cost[(t.name, mode)].value(a.options)
                if model is not None:
                    z3_cost = model.eval(enc.cost(t.name, mode), model_completion=True)
                    if z3_cost.as_long() != want:
                        raise Disagreement(f"cost of {t.name} in mode {mode}: encoding "
                                           f"{z3_cost}, problem {want}")
                if t.cost_ns != want or t.period_ns != periods[t.name]:
                    raise Disagreement(f"{t.name} in mode {mode}: analysis cost "
                                       f"{t.cost_ns} / period {t.period_ns}, encoding "
                                       f"{want} / {periods[t.name]}")
            if ts.policy is Policy.EDF or model is None:
                continue
            # the encoding's relation is a strict total order (a lexicographic key, or
            # distinct priorities), so agreeing on neighbours is agreeing on all pairs
            order = [ts.tasks[i].name for i in ts.order]
            for hi, lo in itertools.pairwise(order):
                for a_, b_, want in ((hi, lo, True), (lo, hi, False)):
                    z = z3.is_true(model.eval(enc.hp(a_, b_), model_completion=True))
                    if z != want:
                        raise Disagreement(f"priority of {a_} over {b_} on {cpu}: "
                                           f"encoding {z}, analysis {want}")

    def _processor(self, model: Any, mode: str, cpu: str, ts: TaskSet, res: Check) -> None:
        prob, enc = self.prob, self.enc
        need_r = enc.with_responses
        if ts.policy is Policy.EDF:
            feasible = edf_demand_test(ts).feasible
            if need_r:
                for er in edf_response_times(ts).responses:
                    res.responses[(er.task, mode)] = er.response_ns
                    if self._guessed_wrong(model, er.task, mode, er.response_ns):
                        self._point_lemma(mode, cpu, ts, er.task, er.response_ns, res,
                                          edf=True)
            if not feasible:
                res.ok = False
                core = edf_core(ts, self.implicit, self._raise)
                res.cuts.append(self._box_cut(mode, cpu, core, "processor"))
                res.failures.append(f"{cpu} (EDF) in mode {mode}")
            return
        rta = response_times(ts)
        for r in rta.responses:
            res.responses[(r.task, mode)] = r.response_ns
            if need_r and self._guessed_wrong(model, r.task, mode, r.response_ns):
                single = r.jobs_in_busy_period == 1 and r.busy_period_ns is not None
                self._point_lemma(mode, cpu, ts, r.task, r.response_ns, res, edf=False,
                                  own_from=max(1, r.busy_period_ns or 0) if single else None)
                self._box_lemma(mode, ts, r.index, rta.order, r.response_ns, r.status, res)
        if rta.schedulable:
            return
        res.ok = False
        res.failures.append(f"{cpu} in mode {mode}: {', '.join(m.task for m in rta.misses)} miss")
        for miss in rta.misses[: self.max_cuts_per_cpu]:
            core = fp_core(ts, miss.index, rta.order, self.implicit, self._raise)
            res.cuts.append(self._fp_cut(mode, cpu, core))
        if cpu in prob.free_priority_cpus:
            oc = opa_core(ts, self.implicit, self._raise)
            if oc is not None:
                res.cuts.append(self._box_cut(mode, cpu, oc, "any-order"))

    # --- cuts ---------------------------------------------------------------------------

    def _raise(self, name: str, period: int, still: Callable[[int], bool]) -> int:
        dom = self.prob.period_domain(name)
        if dom is None:
            return period
        if dom.finite:
            cands = [v for v in dom.enumerate() if v > period]
            lo, hi = -1, len(cands) - 1
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if still(cands[mid]):
                    lo = mid
                else:
                    hi = mid - 1
            return period if lo < 0 else cands[lo]
        assert dom.high is not None
        lo, hi = period, dom.high
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if still(mid):
                lo = mid
            else:
                hi = mid - 1
        return lo

    def _box(self, mode: str, name: str, core: Core) -> list[Any]:
        enc = self.enc
        return [enc.pres(name, mode), enc.T[name] <= core.corner[name],
                enc.cost(name, mode) >= core.costs[name]]

    def _fp_cut(self, mode: str, cpu: str, core: Core) -> Cut:
        enc = self.enc
        assert core.victim is not None
        conj = self._box(mode, core.victim, core)
        for j in core.tasks:
            conj += [*self._box(mode, j, core), enc.hp(j, core.victim)]
        self.cut_count += 1
        above = ", ".join(core.tasks) if core.tasks else "nothing"
        text = (f"on {cpu}{self._in_mode(mode)}, {core.victim} misses its deadline with "
                f"{above} above it whenever {self._periods_text(core)}")
        return Cut(f"cut:{self.cut_count}", z3.Not(z3.And(conj)), "processor", text,
                   self.prob.cpus[cpu].span, core)

    def _box_cut(self, mode: str, cpu: str, core: Core, kind: str) -> Cut:
        conj: list[Any] = []
        for j in core.tasks:
            conj += self._box(mode, j, core)
        self.cut_count += 1
        what = "under EDF" if core.kind == "edf" else "under any priority order"
        text = (f"on {cpu}{self._in_mode(mode)}, {', '.join(core.tasks)} cannot all meet "
                f"their deadlines {what} whenever {self._periods_text(core)}")
        return Cut(f"cut:{self.cut_count}", z3.Not(z3.And(conj)), kind, text,
                   self.prob.cpus[cpu].span, core)

    def _in_mode(self, mode: str) -> str:
        return "" if not self.prob.app.modes else f" in mode {mode}"

    def _periods_text(self, core: Core) -> str:
        parts = []
        for name in (core.victim, *core.tasks):
            if name is None:
                continue
            dom = self.prob.period_domain(name)
            corner = format_time(core.corner[name])
            if dom is None:
                parts.append(f"{name}.period = {corner}")
            elif core.corner[name] >= dom.maximum:
                parts.append(f"{name}.period is anything it may be (up to {corner})")
            else:
                parts.append(f"{name}.period <= {corner}")
        return ", ".join(parts)

    # --- response lemmas ----------------------------------------------------------------

    def _matters(self, p: str) -> bool:
        return self.used_responses is None or p in self.used_responses

    def _guessed_wrong(self, model: Any, p: str, mode: str, resp: int | None) -> bool:
        """Whether Z3's value of a response that matters differs from the analysis'
        (lemmas are learnt only then: they pin the responses Z3 reasoned wrongly about)."""
        if not self._matters(p):
            return False
        if model is None:
            return True
        enc = self.enc
        inf = z3.is_true(model.eval(enc.inf[(p, mode)], model_completion=True))
        r = model.eval(enc.R[(p, mode)], model_completion=True).as_long()
        return (resp is None) != inf or (resp is not None and r != resp)

    def _point_lemma(self, mode: str, cpu: str, ts: TaskSet, name: str, resp: int | None,
                     res: Check, *, edf: bool, own_from: int | None = None) -> None:
        """Exact: everything that determines the response of ``name`` as now -> its value.

        ``own_from``: under fixed priorities, when the level busy period holds one job
        (it ends at ``w <= T``), the response is the same for every own period ``>= w``."""
        enc, prob = self.enc, self.prob
        own = enc.T[name] >= own_from if own_from is not None \
            else enc.T[name] == self._t(ts, name)
        key: list[Any] = [enc.pres(name, mode), own,
                          enc.cost(name, mode) == self._c(ts, name)]
        present = {t.name for t in ts.tasks}
        rank = {ts.tasks[i].name: r for r, i in enumerate(ts.order)}
        for k in prob.on_cpu(cpu, mode):
            if k == name:
                continue
            if edf:
                if k in present:
                    key += [enc.pres(k, mode), enc.T[k] == self._t(ts, k),
                            enc.cost(k, mode) == self._c(ts, k)]
                else:
                    key.append(z3.Not(enc.pres(k, mode)))
            elif k in present and rank[k] < rank[name]:
                key += [enc.pres(k, mode), enc.hp(k, name), enc.T[k] == self._t(ts, k),
                        enc.cost(k, mode) == self._c(ts, k)]
            else:
                key.append(z3.Not(z3.And(enc.pres(k, mode), enc.hp(k, name))))
        r, inf = enc.R[(name, mode)], enc.inf[(name, mode)]
        value = inf if resp is None else z3.And(z3.Not(inf), r == resp)
        self._lemma(z3.Implies(z3.And(key), value), res)

    def _box_lemma(self, mode: str, ts: TaskSet, index: int, order: tuple[int, ...],
                   resp: int | None, status: ResponseStatus, res: Check) -> None:
        """Fixed priority, monotone: at least this much interference -> at least this
        response (or unbounded, when the level utilization exceeds 1)."""
        if resp is None and status is not ResponseStatus.UNBOUNDED:
            return
        enc = self.enc
        t = ts.tasks[index]
        rank = list(order).index(index)
        conj = [enc.pres(t.name, mode), enc.T[t.name] <= t.period_ns,
                enc.cost(t.name, mode) >= t.cost_ns]
        for j in order[:rank]:
            h = ts.tasks[j]
            conj += [enc.pres(h.name, mode), enc.hp(h.name, t.name),
                     enc.T[h.name] <= h.period_ns, enc.cost(h.name, mode) >= h.cost_ns]
        r, inf = enc.R[(t.name, mode)], enc.inf[(t.name, mode)]
        value = inf if resp is None else z3.Or(inf, r >= resp)
        self._lemma(z3.Implies(z3.And(conj), value), res)

    def _lemma(self, e: Any, res: Check) -> None:
        key = e.sexpr()
        if key not in self.seen_lemmas:
            self.seen_lemmas.add(key)
            res.lemmas.append(e)

    @staticmethod
    def _t(ts: TaskSet, name: str) -> int:
        return ts.tasks[ts.index(name)].period_ns

    @staticmethod
    def _c(ts: TaskSet, name: str) -> int:
        return ts.tasks[ts.index(name)].cost_ns

    def _response_consistency(self, model: Any, res: Check) -> None:
        """The proposal is judged with Z3's response values: they must be the analysis'."""
        if model is None:
            return
        enc = self.enc
        for (p, mode), resp in res.responses.items():
            if not self._matters(p):
                continue
            inf = z3.is_true(model.eval(enc.inf[(p, mode)], model_completion=True))
            r = model.eval(enc.R[(p, mode)], model_completion=True).as_long()
            if (resp is None) != inf or (resp is not None and r != resp):
                res.ok = False
                res.failures.append(f"response of {p} in mode {mode} was guessed")

    # --- flows and queues ---------------------------------------------------------------

    def timing_key(self, res: Check, names: set[str], timed: set[str], mode: str
                   ) -> list[Any]:
        """The proposal's timing of ``names`` in ``mode`` (periods; responses of
        ``timed``; the options), as Z3 conditions: what a flow or queue verdict is a
        function of."""
        enc = self.enc
        key: list[Any] = []
        procs = res.system.process_map()
        for n in sorted(names):
            key += [enc.pres(n, mode), enc.T[n] == procs[n].period_ns]
            if n not in timed:
                continue
            rv = res.responses.get((n, mode))
            r, inf = enc.R[(n, mode)], enc.inf[(n, mode)]
            key.append(inf if rv is None else z3.And(z3.Not(inf), r == rv))
        key += [enc.sel[(c, o)] for c, o in res.assignment.options.items()]
        return key

    def flow_names(self, flow: Any) -> tuple[set[str], set[str]]:
        steps = flow.steps
        names = {x.src_process for x in steps} | {x.dst_process for x in steps}
        return names, self._timed(steps, "")

    def _timed(self, steps: Any, mode: str) -> set[str]:
        """The processes of a flow whose response time its verdict depends on: the last
        one, and the producer of every hop that is not delayed. A delayed (LET) hop
        publishes at the producer's deadline, so its producer's response enters only as
        "meets its deadline", which every schedulable assignment satisfies
        (``analysis/dataflow.py``)."""
        out = {steps[-1].dst_process}
        timing = {(c.src_process, c.src_port, c.dst_process, c.dst_port): c.timing
                  for c in self.prob.app.connections}
        for x in steps:
            key = (x.src_process, x.src_port, x.dst_process, x.dst_port)
            if timing.get(key, Timing.DELAYED) is not Timing.DELAYED:
                out.add(x.src_process)
                out.add(x.dst_process)
        del mode
        return out

    def _requirements(self, model: Any, res: Check) -> None:
        """Flow latencies and event queues, judged by the analysis itself."""
        prob = self.prob
        report = analyse_system(res.system, AnalysisConfig(sensitivity=False, advice=False))
        app_rep = next(a for a in report.applications if a.name == prob.app.name)
        verdict = report.verdict
        for f in verdict.reasons:
            if f.application != prob.app.name or f.kind.value == "processor_infeasible":
                continue
            if f.flow is not None:
                steps = f.flow.flow.steps
                names = {x.src_process for x in steps} | {x.dst_process for x in steps}
                timed = self._timed(steps, f.mode)
                kind, span, what = "flow", f.flow.flow.span, f"flow {f.flow.flow.name}"
            elif f.connection is not None:
                c = f.connection.connection
                names = {c.src_process, c.dst_process}
                timed = names if c.timing is not Timing.DELAYED else set()
                kind, span, what = "queue", c.span, f"queue {c.label}"
            else:
                continue
            res.ok = False
            res.failures.append(f"{what} in mode {f.mode}")
            if f.flow is not None:
                box_cuts = self._flow_cut(res, f.flow, f.mode, what, span)
                if box_cuts:
                    res.cuts.extend(box_cuts)
                    continue
            key = self.timing_key(res, names, timed, f.mode)
            self.cut_count += 1
            periods = ", ".join(f"{n}.period = "
                                f"{format_time(res.system.process_map()[n].period_ns or 0)}"
                                for n in sorted(names))
            text = f"{what} is not met{self._in_mode(f.mode)} when {periods}"
            res.cuts.append(Cut(f"cut:{self.cut_count}", z3.Not(z3.And(key)), kind, text,
                                span))
        del app_rep


    # --- flows: interval cuts (metah_py.synth.flowcuts) -----------------------------------

    def _flow_cut(self, res: Check, fr: FlowReport, mode: str, what: str, span: Span
                  ) -> list[Cut]:
        """The refuted flow's timing generalised to boxes of periods over which a lower
        bound of the analysis' figure exceeds the requirement (none: no such bound at
        this point; the caller excludes the point)."""
        prob, enc = self.prob, self.enc
        steps = fr.flow.steps
        chain = (steps[0].src_process, *(x.dst_process for x in steps))
        if any(a.dst_process != b.src_process for a, b in itertools.pairwise(steps)):
            return []
        timing = {(c.src_process, c.src_port, c.dst_process, c.dst_port): c.timing
                  for c in prob.app.connections}
        delayed = tuple(timing.get((x.src_process, x.src_port, x.dst_process, x.dst_port),
                                   Timing.DELAYED) is Timing.DELAYED for x in steps)
        shape = FlowShape(chain, delayed)
        last = shape.last
        rv = res.responses.get((last, mode))
        if rv is None or fr.last_response_ns != rv or (last, mode) not in enc.R:
            return []
        procs = res.system.process_map()
        point = {n: procs[n].period_ns or 0 for n in chain}
        explicit = {n: d for n in chain if (d := prob.explicit_deadline(n)) is not None}
        coords = sorted({shape.first, *(p for p in shape.producers() if p not in explicit)})

        def top(n: str) -> int:
            dom = prob.period_domain(n)
            return point[n] if dom is None else dom.maximum

        def bottom(n: str) -> int:
            dom = prob.period_domain(n)
            return point[n] if dom is None else dom.minimum

        def values(n: str) -> list[int] | None:
            dom = prob.period_domain(n)
            if dom is None:
                return [point[n]]
            return list(dom.enumerate()) if dom.finite else None

        # every bound that works gives a cut: the gcd gap with T_1 fixed (T_2 over an
        # interval), with T_2 fixed (T_1 over an interval), and the monotone one
        tries: list[tuple[str, int, str | None]] = []
        if fr.latency_met is False and fr.required_ns is not None:
            if delayed[0] and chain[1] != chain[0] and point[chain[0]] % point[chain[1]]:
                tries += [("reaction", fr.required_ns, "consumer"),
                          ("reaction", fr.required_ns, "producer")]
            tries.append(("reaction", fr.required_ns, None))
        if fr.age_met is False and fr.required_age_ns is not None:
            tries.append(("age", fr.required_age_ns, None))
        cuts: list[Cut] = []
        first, second = shape.first, chain[1]
        for figure, req, gap in tries:
            box: Box = {n: (point[n], top(n)) for n in coords}
            if gap is not None:
                box[first] = (point[first], point[first])
                box[second] = (point[second], point[second])

            def bound(b: Box, figure: str = figure, gap: str | None = gap) -> int | None:
                if figure == "age":
                    return age_bound(shape, b, explicit, rv)
                return reaction_bound(shape, b, explicit, rv, gap=gap is not None)

            def beats(b: Box, req: int = req) -> bool:
                v = bound(b)
                return v is None or v > req

            if not beats(box):
                continue
            if gap is not None:  # the free one's interval around its value, upwards first
                n = second if gap == "consumer" else first
                lo = point[n]
                hi = self._widen(_probe(beats, box, n, lo=lo), lo, top(n), values(n))
                box[n] = (lo, hi)
                lo = self._widen(_probe(beats, box, n, hi=hi), lo, bottom(n), values(n),
                                 down=True)
                box[n] = (lo, hi)
            for n in coords:
                if gap is not None and n in (first, second):
                    continue
                hi_n = box[n][1]
                lo_n = self._widen(_probe(beats, box, n, hi=hi_n),
                                   box[n][0], bottom(n), values(n), down=True)
                box[n] = (lo_n, hi_n)
            cuts.append(self._flow_box_cut(res, shape, mode, box, gap, rv, what, span))
        return cuts

    def _flow_box_cut(self, res: Check, shape: FlowShape, mode: str, box: Box,
                      gap: str | None, rv: int, what: str, span: Span) -> Cut:
        prob, enc = self.prob, self.enc
        conj: list[Any] = [enc.pres(n, mode) for n in sorted(set(shape.chain))]
        shown = []
        for n in sorted(box):
            lo, hi = box[n]
            dom = prob.period_domain(n)
            if dom is None:
                continue  # a fixed period: nothing to say
            t = enc.T[n]
            if lo == hi:
                conj.append(t == lo)
                shown.append(f"{n}.period = {format_time(lo)}")
                continue
            if lo > dom.minimum:
                conj.append(t >= lo)
            if hi < dom.maximum:
                conj.append(t <= hi)
            shown.append(f"{n}.period in {format_time(lo)} .. {format_time(hi)}"
                         if hi < dom.maximum else f"{n}.period >= {format_time(lo)}")
        first, second = shape.first, shape.chain[1]
        if gap == "consumer":  # T_1 fixed: T_2's divisors of it are excepted
            p1 = box[first][0]
            lo2, hi2 = box[second]
            skip = list(excluded_divisors(p1, lo2, hi2))
            if prob.period_domain(second) is not None:
                conj += [enc.T[second] != d for d in skip]
            if skip:
                shown.append(f"{second}.period not dividing {format_time(p1)}")
        elif gap == "producer":  # T_2 fixed: T_1's multiples of it are excepted
            p2 = box[second][0]
            lo1, hi1 = box[first]
            if -(-lo1 // p2) * p2 <= hi1:
                if prob.period_domain(first) is not None:
                    conj.append(enc.T[first] % p2 != 0)
                shown.append(f"{first}.period not a multiple of {format_time(p2)}")
        r, inf = enc.R[(shape.last, mode)], enc.inf[(shape.last, mode)]
        conj.append(z3.Or(inf, r >= rv))
        shown.append(f"{shape.last}.response >= {format_time(rv)}")
        conj += [enc.sel[(c, o)] for c, o in res.assignment.options.items()]
        self.cut_count += 1
        text = f"{what} is not met{self._in_mode(mode)} when {', '.join(shown)}"
        return Cut(f"cut:{self.cut_count}", z3.Not(z3.And(conj)), "flow", text, span,
                   box=dict(box))


def _probe(beats: Callable[[Box], bool], box: Box, name: str, *, lo: int | None = None,
           hi: int | None = None) -> Callable[[int], bool]:
    """``beats`` of ``box`` with the interval of ``name`` from ``lo`` to the probed value
    (or from the probed value to ``hi``)."""
    def probe(v: int) -> bool:
        return beats({**box, name: (lo, v) if lo is not None else (v, hi if hi is not None
                                                                    else v)})
    return probe


def _interval(hopeless: Callable[[dict[str, tuple[int, int]]], bool],
              box: dict[str, tuple[int, int]], name: str, lo: int | None, hi: int | None
              ) -> Callable[[int], bool]:
    """``hopeless`` with the interval of ``name`` from ``lo`` to the probed bound (or
    from the probed bound to ``hi``)."""
    def probe(v: int) -> bool:
        span = (lo, v) if lo is not None else (v, hi if hi is not None else v)
        return hopeless({**box, name: span})
    return probe
