"""Simulation of a whole model: one entry for every (application, mode) and one
cross-check of what the simulator saw against what the analysis computed.

:func:`simulate_system` is what ``metah simulate`` and ``metah report`` run;
:func:`simulate_mode` simulates one mode's processors; the renderers (text, JSON, Chrome
trace, Gantt SVG, HTML) in :mod:`metah_py.generate.timeline` and the commands only read
the :class:`ProcessorRun` results. The engine is :func:`metah_py.analysis.simulate.simulate`
(written independently of the analyses).

The task sets are the analysis' own (:func:`metah_py.analysis.system.mode_tasksets`), so
the simulated jobs cost exactly what the analysis charges (execution time plus context
switches, dispatch and transfer overheads) and start at the declared offsets.

Cross-check (per processor): every observed worst response is at most the analysed one
(the analysis is an upper bound; with offsets it ignores the offsets and may be
pessimistic). For **synchronous release, fixed priority and implicit deadlines** over at
least one hyperperiod the two must be *equal*: time 0 is a critical instant (Liu &
Layland 1973) and the level-i busy period from it lies inside the first hyperperiod when
the utilization is at most 1, so the simulation observes exactly the worst case that the
response-time analysis (Joseph & Pandya 1986; Lehoczky 1990 for R > T) computes. With
synchronous release and implicit deadlines, the simulation misses a deadline exactly
when the analysis says the processor is infeasible, for FP and EDF alike.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from metah_py.analysis.report import ModeReport, ProcessorReport, SystemReport
from metah_py.analysis.simulate import SimulationResult, default_horizon, simulate
from metah_py.analysis.system import DEFAULT_MODE, AnalysisConfig, analyse_system, mode_tasksets
from metah_py.analysis.taskset import TaskSet
from metah_py.lang.times import format_time
from metah_py.model import Application, Mode, Policy, System

__all__ = [
    "CrossCheck",
    "ModeRuns",
    "ProcessorRun",
    "all_modes",
    "cross_check",
    "estimated_jobs",
    "mode_jobs",
    "simulate_mode",
    "simulate_system",
]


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
                  horizon_ns: int | None = None, record: bool = True) -> list[ProcessorRun]:
    """Simulate every processor of ``mode`` (declaration order)."""
    reports = {p.name: p for p in mode_report.processors}
    procs = system.processor_map()
    runs = []
    for cpu, (ts, _members) in mode_tasksets(system, app, mode).items():
        # with release jitter: every first job released as late as its jitter allows,
        # the later ones at their arrival (one legal pattern; the analysis bounds all)
        result = simulate(ts, horizon_ns, record=record,
                          release_delay=_first_job_late(ts) if ts.has_jitter else None)
        runs.append(ProcessorRun(app.name, mode.name, cpu, procs[cpu].scheduling, ts, result,
                                 reports[cpu], horizon_ns is None))
    return runs


def cross_check(run: ProcessorRun) -> CrossCheck:
    """Observed versus analysed responses and misses (see the module docstring)."""
    res = run.result
    analysed = {p.name: p.response_time_ns for p in run.analysis.processes}
    covers_h = res.horizon_ns >= run.taskset.hyperperiod_ns
    fp = run.scheduling.is_fixed_priority
    exact_case = run.synchronous and run.implicit_deadlines and covers_h
    expect_equal = fp and exact_case
    problems: list[str] = []
    unbounded: list[str] = []
    for st in res.stats:
        r = analysed.get(st.task)
        obs = st.max_response_ns
        if r is None:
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
                    on_mode: Callable[[str], None] | None = None) -> list[ModeRuns]:
    """Simulate every processor of the ``selected`` (application, mode) pairs and
    cross-check each against the analysis.

    ``report`` is the analysis to check against (default: computed here for the selected
    modes, without sensitivity and advice, which the cross-check does not read). A mode in
    which a processor would release more than ``max_jobs`` jobs is not simulated (its
    :class:`ModeRuns` has no runs and says how many). ``on_mode(name)`` is called as each
    mode is done (commands draw progress with it)."""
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
                            tuple(simulate_mode(system, app, mode, mrep, horizon_ns, record)),
                            None, horizon_ns))
        if on_mode is not None:
            on_mode(mode.name)
    return out
