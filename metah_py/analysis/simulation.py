"""Simulation of a whole model: one entry for every (application, mode) and one
cross-check of what the simulator saw against what the analysis computed.

:func:`simulate_system` is what ``metah simulate`` and ``metah report`` run;
:func:`simulate_mode` simulates one mode's processors; the renderers (text, JSON, Chrome
trace, Gantt SVG, HTML) in :mod:`metah_py.generate.timeline` and the commands only read
the :class:`ProcessorRun` results. The engine is :func:`metah_py.analysis.simulate.simulate`
(written independently of the analyses).

The task sets are the analysis' own (:func:`metah_py.analysis.system.mode_tasksets`), so
the simulated jobs cost exactly what the analysis charges (execution time plus context
switches, dispatch and transfer overheads) and start at the declared offsets; the
simulator runs non-preemptive nodes and processes without preemption and locks shared
data with the processor's protocol (immediate ceiling / SRP).

Cross-check (per processor): every observed worst response is at most the analysed one
(the analysis is an upper bound; with offsets it ignores the offsets and may be
pessimistic). For **synchronous release, fixed priority and implicit deadlines** over at
least one hyperperiod the two must be *equal*: time 0 is a critical instant (Liu &
Layland 1973) and the level-i busy period from it lies inside the first hyperperiod when
the utilization is at most 1, so the simulation observes exactly the worst case that the
response-time analysis (Joseph & Pandya 1986; Lehoczky 1990 for R > T) computes. With
synchronous release and implicit deadlines, the simulation misses a deadline exactly
when the analysis says the processor is infeasible, for FP and EDF alike. With blocking
(shared data, non-preemptive code) only the bound is checked: the synchronous release
is then not the critical instant (a lower-priority job must start just before it).

Options (:class:`SimOptions`, ``metah simulate --exec/--releases/--seed``): execution
times worst-case (the default), best-case, or drawn per job from ``best .. worst``
(seeded integers), and releases strictly periodic (the default) or sporadic (seeded
inter-arrival times ``>= T``). The analysis bounds every such run (fixed priority and EDF
response-time analyses are sustainable in execution times and inter-arrival times,
Baruah & Burns 2006), so the cross-check still demands ``observed <= analysed``;
equality is expected only for the default worst-case periodic run. Flows: the observed
reaction (latency) and data age of every flow (:mod:`metah_py.analysis.sim_flows`) must
stay within the analysed bounds; with sporadic releases they are reported but not
compared (the flow analysis assumes periodic dispatches).
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

from metah_py.analysis.dataflow import BufferReport
from metah_py.analysis.report import ModeReport, ProcessorReport, SystemReport
from metah_py.analysis.sim_flows import FlowObservation, JobTimes, job_times, observe_flow
from metah_py.analysis.simulate import SimulationResult, default_horizon, simulate
from metah_py.analysis.system import (
    DEFAULT_MODE,
    AnalysisConfig,
    analyse_system,
    mode_tasksets,
    node_layout,
)
from metah_py.analysis.taskset import Task, TaskSet
from metah_py.lang.times import format_time
from metah_py.model import Application, Mode, Policy, System, Timing

__all__ = [
    "EXEC_CHOICES",
    "RELEASE_CHOICES",
    "CrossCheck",
    "ModeRuns",
    "ProcessorRun",
    "SimOptions",
    "all_modes",
    "cross_check",
    "estimated_jobs",
    "mode_jobs",
    "simulate_mode",
    "simulate_system",
]


EXEC_CHOICES = ("worst", "best", "random")
RELEASE_CHOICES = ("periodic", "sporadic")


@dataclass(frozen=True, slots=True)
class SimOptions:
    """How jobs execute and arrive in a simulation (the default: the analysis' worst case,
    every job at its worst-case execution time, strictly periodic releases)."""

    execution: Literal["worst", "best", "random"] = "worst"
    """``best``: every job at its best-case time; ``random``: each job's time drawn
    uniformly from ``best .. worst`` (integer ns, seeded)."""
    releases: Literal["periodic", "sporadic"] = "periodic"
    """``sporadic``: the first job at the offset, then each inter-arrival time exactly
    the period with probability 1/2, otherwise uniform in ``(T, 2T]`` (seeded)."""
    seed: int = 0

    @property
    def is_default(self) -> bool:
        return self.execution == "worst" and self.releases == "periodic"

    def draws(self, ts: TaskSet, scope: str
              ) -> tuple[Callable[[int, int], int] | None, Callable[[int, int], int] | None]:
        """``(job_cost, inter_arrival)`` for :func:`simulate` (``None``: the default).

        Each task draws from its own stream, seeded by ``(seed, scope, task, what)``, so a
        job's draw does not depend on the order the simulator asks in (jobs of one task
        are asked in order)."""
        tasks = ts.tasks
        cost = None
        if self.execution == "best":
            best = [min(t.wcet_ns if t.bcet_ns is None else t.bcet_ns, t.wcet_ns)
                    + t.overhead_ns for t in tasks]
            cost = _fixed(best)
        elif self.execution == "random":
            cost = _drawn(tasks, self.seed, scope, "exec", lambda t, r: r.randint(
                min(t.wcet_ns if t.bcet_ns is None else t.bcet_ns, t.wcet_ns),
                t.wcet_ns) + t.overhead_ns)
        gap = None
        if self.releases == "sporadic":
            gap = _drawn(tasks, self.seed, scope, "gap", lambda t, r: t.period_ns if
                         r.randrange(2) == 0 else t.period_ns + r.randint(1, t.period_ns))
        return cost, gap

    def describe(self) -> str:
        """In words, for the text output (empty for the default)."""
        if self.is_default:
            return ""
        parts = []
        if self.execution != "worst":
            parts.append({"best": "best-case execution times",
                          "random": "execution times drawn from best..worst"}[
                              self.execution])
        if self.releases == "sporadic":
            parts.append("sporadic releases (inter-arrival >= period)")
        return ", ".join(parts) + f", seed {self.seed}"


def _fixed(values: list[int]) -> Callable[[int, int], int]:
    return lambda i, k: values[i]


def _drawn(tasks: Sequence[Task], seed: int, scope: str, what: str,
           draw: Callable[[Task, random.Random], int]) -> Callable[[int, int], int]:
    """Per task ``i`` a seeded stream; job ``k``'s value is the ``k``-th draw (cached)."""
    rngs = [random.Random(f"{seed}/{scope}/{t.name}/{what}") for t in tasks]
    seen: list[list[int]] = [[] for _ in tasks]

    def value(i: int, k: int) -> int:
        vals = seen[i]
        while len(vals) <= k:
            vals.append(draw(tasks[i], rngs[i]))
        return vals[k]

    return value


@dataclass(frozen=True, slots=True)
class CrossCheck:
    ok: bool
    expect_equal: bool
    """Synchronous fixed priority, implicit deadlines, at least one hyperperiod: observed
    worst responses must equal the analysed ones."""
    problems: tuple[str, ...]
    unbounded: tuple[str, ...] = ()
    """Processes whose analysed response is unbounded or not computed: nothing to
    compare; :func:`check_summary` says what was observed instead."""


@dataclass(frozen=True, slots=True)
class ProcessorRun:
    """One processor of one mode: its task set, what the simulator saw and what the
    analysis computed."""

    app: str
    mode: str
    processor: str
    scheduling: Policy
    taskset: TaskSet
    result: SimulationResult
    analysis: ProcessorReport
    default_horizon: bool
    options: SimOptions = field(default_factory=SimOptions)
    flows: tuple[FlowObservation, ...] = ()
    """The flows whose last process runs here, as observed (needs recorded jobs)."""
    marks: tuple[tuple[int, str], ...] = ()
    """Instants drawn across the processor's tracks (``metah simulate --modes``: the
    mode-change requests, the new processes' first release, the change's completion)."""

    @property
    def synchronous(self) -> bool:
        return all(t.offset_ns == 0 and t.jitter_ns == 0 for t in self.taskset.tasks)

    @property
    def implicit_deadlines(self) -> bool:
        return all(t.deadline_ns == t.period_ns for t in self.taskset.tasks)

    @property
    def check(self) -> CrossCheck:
        return cross_check(self)


def estimated_jobs(ts: TaskSet, horizon_ns: int | None) -> int:
    """Jobs released in the horizon (default: the simulator's default horizon)."""
    h = default_horizon(ts) if horizon_ns is None else horizon_ns
    return sum(-(-max(0, h - t.offset_ns) // t.period_ns) for t in ts.tasks)


def _first_job_late(ts: TaskSet) -> Callable[[int, int], int]:
    jitters = [t.jitter_ns for t in ts.tasks]
    return lambda i, k: jitters[i] if k == 0 else 0


def simulate_mode(system: System, app: Application, mode: Mode, mode_report: ModeReport,
                  horizon_ns: int | None = None, record: bool = True,
                  options: SimOptions | None = None) -> list[ProcessorRun]:
    """Simulate every processor of ``mode`` (declaration order); with ``record``, observe
    the mode's flows too (:attr:`ProcessorRun.flows`)."""
    opts = options or SimOptions()
    reports = {p.name: p for p in mode_report.processors}
    procs = system.processor_map()
    runs = []
    for cpu, (ts, members) in mode_tasksets(system, app, mode).items():
        # with release jitter: every first job released as late as its jitter allows,
        # the later ones at their arrival (one legal pattern; the analysis bounds all)
        layout = [node_layout(m, mode) for m in members]
        cost, gap = opts.draws(ts, f"{app.name}/{mode.name}/{cpu}")
        result = simulate(ts, horizon_ns, record=record,
                          release_delay=_first_job_late(ts) if ts.has_jitter else None,
                          nodes=layout if any(np for ns in layout for _, np in ns) else None,
                          job_cost=cost, inter_arrival=gap)
        runs.append(ProcessorRun(app.name, mode.name, cpu, procs[cpu].scheduling, ts, result,
                                 reports[cpu], horizon_ns is None, opts))
    if record:
        runs = _with_flows(runs, opts)
    return runs


def _with_flows(runs: list[ProcessorRun], opts: SimOptions) -> list[ProcessorRun]:
    """Attach to each run the observation of the flows its processor reports."""
    if not any(r.analysis.flows for r in runs):
        return runs
    jobs: dict[str, dict[int, JobTimes]] = {}
    horizon = {}
    cpu_of = {}
    deadline = {}
    conns: dict[tuple[str, str, str, str], BufferReport] = {}
    for r in runs:
        jobs.update(job_times(r.result))
        for t in r.taskset.tasks:
            horizon[t.name] = r.result.horizon_ns
            cpu_of[t.name] = r.processor
            deadline[t.name] = t.deadline_ns
        for br in r.analysis.connections:
            c = br.connection
            conns[(c.src_process, c.src_port, c.dst_process, c.dst_port)] = br
    out = []
    for r in runs:
        seen = []
        for fr in r.analysis.flows:
            steps = fr.flow.steps
            names = [steps[0].src_process] + [s.dst_process for s in steps]
            hops = [conns.get((s.src_process, s.src_port, s.dst_process, s.dst_port))
                    for s in steps]
            if any(h is None for h in hops) or any(n not in horizon for n in names):
                continue
            crossing = [h for h in hops if h is not None
                        and cpu_of[h.connection.src_process] != cpu_of[
                            h.connection.dst_process]
                        and h.connection.timing is not Timing.DELAYED]
            compared, note = True, ""
            if opts.releases == "sporadic":
                compared, note = False, ("sporadic releases: the flow analysis assumes "
                                         "periodic dispatches")
            elif crossing:
                compared, note = False, ("a non-delayed connection crosses processors: "
                                         "the network is not simulated")
            seen.append(observe_flow(fr, r.processor, [h for h in hops if h is not None],
                                     [deadline[n] for n in names[:-1]], jobs,
                                     min(horizon[n] for n in names), compared, note))
        out.append(replace(r, flows=tuple(seen)) if seen else r)
    return out


def cross_check(run: ProcessorRun) -> CrossCheck:
    """Observed versus analysed responses and misses (see the module docstring)."""
    res = run.result
    analysed = {p.name: p.response_time_ns for p in run.analysis.processes}
    covers_h = res.horizon_ns >= run.taskset.hyperperiod_ns
    fp = run.scheduling.is_fixed_priority
    # blocking (shared data, non-preemptive code) needs a lower-priority job to start just
    # before the critical instant: the synchronous release does not show it
    blocking = run.taskset.has_blocking or any(p.blocking_ns for p in run.analysis.processes)
    exact_case = run.synchronous and run.implicit_deadlines and covers_h and not blocking
    # best-case / drawn execution times and sporadic releases: the analysis still bounds
    # every response, but no longer is it attained, nor does a miss follow infeasibility
    exact_case = exact_case and run.options.is_default
    expect_equal = fp and exact_case
    problems: list[str] = []
    unbounded: list[str] = []
    # an analysis of the declared offset pattern (exact, or offset transactions) does not
    # bound releases that drift from it (sporadic): nothing to compare then
    offsets = getattr(run.analysis, "offsets", None)
    method = getattr(getattr(offsets, "method", None), "value", "synchronous")
    drifted = run.options.releases == "sporadic" and method in ("exact_simulation",
                                                                "offset_transactions")
    for st in res.stats:
        r = analysed.get(st.task)
        obs = st.max_response_ns
        if r is None or drifted:
            unbounded.append(st.task)
            continue
        if obs is not None and obs > r:
            problems.append(f"{st.task}: observed response {format_time(obs)} exceeds the "
                            f"analysed worst case {format_time(r)}")
        elif expect_equal and obs is not None and obs != r and st.completed == st.jobs:
            problems.append(f"{st.task}: observed worst response {format_time(obs)} differs "
                            f"from the analysed {format_time(r)} (they must be equal for "
                            "synchronous fixed priority with implicit deadlines)")
        if st.completed < st.jobs and res.end_ns - res.horizon_ns + 1 > r:
            problems.append(f"{st.task}: a job is still unfinished "
                            f"{format_time(res.end_ns - res.horizon_ns + 1)} after its "
                            f"release, beyond the analysed worst case {format_time(r)}")
    if exact_case:
        missed = res.misses > 0
        if missed == run.analysis.feasible:
            problems.append(
                f"the simulation {'misses' if missed else 'meets'} every deadline "
                f"{'at least once' if missed else ''} but the analysis says the processor is "
                f"{'feasible' if run.analysis.feasible else 'infeasible'}".replace("  ", " "))
    for fo in run.flows:
        problems.extend(fo.problems)
    return CrossCheck(not problems, expect_equal, tuple(problems), tuple(unbounded))




@dataclass(frozen=True, slots=True)
class ModeRuns:
    """Simulation of one mode: ``runs`` per processor, or, when the mode was too long to
    simulate (``max_jobs``), no runs and ``jobs`` the largest number of jobs one of its
    processors would have released."""

    app: str
    mode: str
    runs: tuple[ProcessorRun, ...]
    jobs: int | None = None
    """Set when the mode was skipped: the jobs in the horizon of its biggest processor."""
    horizon_ns: int | None = None
    """The horizon asked for (``None``: the default, the hyperperiod)."""


def mode_jobs(system: System, app: Application, mode: Mode, horizon_ns: int | None
              ) -> dict[str, tuple[TaskSet, int]]:
    """Per processor of ``mode``: its task set and the jobs it releases in the horizon
    (default: the hyperperiod), to refuse a run too big to simulate before running it."""
    return {cpu: (ts, estimated_jobs(ts, horizon_ns))
            for cpu, (ts, _) in mode_tasksets(system, app, mode).items()}


def all_modes(system: System, modes: Sequence[str] | None = None
              ) -> list[tuple[Application, Mode]]:
    """Every (application, mode) of the model, in declaration order (only the named modes
    when ``modes`` is given; a model without modes has one, ``default``)."""
    return [(app, mode) for app in system.applications
            for mode in app.modes or (DEFAULT_MODE,)
            if modes is None or mode.name in modes]


def simulate_system(system: System, selected: Sequence[tuple[Application, Mode]],
                    horizon_ns: int | None = None, *, record: bool = True,
                    report: SystemReport | None = None,
                    max_jobs: int | None = None,
                    on_mode: Callable[[str], None] | None = None,
                    options: SimOptions | None = None) -> list[ModeRuns]:
    """Simulate every processor of the ``selected`` (application, mode) pairs and
    cross-check each against the analysis.

    ``report`` is the analysis to check against (default: computed here for the selected
    modes, without sensitivity and advice, which the cross-check does not read). A mode in
    which a processor would release more than ``max_jobs`` jobs is not simulated (its
    :class:`ModeRuns` has no runs and says how many). ``on_mode(name)`` is called as each
    mode is done (commands draw progress with it). ``options``: execution times and
    releases (:class:`SimOptions`; default: the worst case, periodic)."""
    if report is None:
        names = tuple(sorted({m.name for _, m in selected}))
        report = analyse_system(system, AnalysisConfig(modes=names, sensitivity=False,
                                                       advice=False))
    by_app = {a.name: a for a in report.applications}
    out: list[ModeRuns] = []
    for app, mode in selected:
        if max_jobs is not None:
            jobs = max((n for _, n in mode_jobs(system, app, mode, horizon_ns).values()),
                       default=0)
            if jobs > max_jobs:
                out.append(ModeRuns(app.name, mode.name, (), jobs, horizon_ns))
                if on_mode is not None:
                    on_mode(mode.name)
                continue
        mrep = next(m for m in by_app[app.name].modes if m.name == mode.name)
        out.append(ModeRuns(app.name, mode.name,
                            tuple(simulate_mode(system, app, mode, mrep, horizon_ns, record,
                                                options)),
                            None, horizon_ns))
        if on_mode is not None:
            on_mode(mode.name)
    return out
