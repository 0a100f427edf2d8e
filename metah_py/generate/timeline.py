"""Simulated schedules of a model: running the simulator per processor, the cross-check
against the analysis, a Gantt chart (SVG, like the paper's Figure 8) and a Chrome trace
(JSON, opens in Perfetto).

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

import io
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from metah_py.analysis.render import policy_name
from metah_py.analysis.report import ModeReport, ProcessorReport
from metah_py.analysis.simulate import EventKind, SimulationResult, default_horizon, simulate
from metah_py.analysis.system import mode_tasksets
from metah_py.analysis.taskset import TaskSet
from metah_py.generate.chrome import instant, slice_event, tracks
from metah_py.lang.times import format_time
from metah_py.model import Application, Mode, Scheduling, System

__all__ = [
    "CrossCheck",
    "ProcessorRun",
    "check_summary",
    "chrome_trace",
    "cross_check",
    "estimated_jobs",
    "gantt_svg",
    "run_json",
    "simulate_mode",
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
    scheduling: Scheduling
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
    fp = run.scheduling is not Scheduling.EDF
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


def check_summary(run: ProcessorRun) -> str:
    """The cross-check in one sentence (without the verdict word): what was compared, and
    what was observed where the analysis gives no bound."""
    chk = run.check
    res = run.result
    if not chk.ok:
        return "; ".join(chk.problems)
    rel = "=" if chk.expect_equal else "<="
    names = [st.task for st in res.stats if st.task not in chk.unbounded]
    if not chk.unbounded:
        text = f"observed {rel} analysed for every process"
    elif names:
        text = f"observed {rel} analysed for {', '.join(names)}"
    else:
        text = "no analysed bound to compare with"
    if chk.expect_equal and names:
        text += " (synchronous fixed priority, implicit deadlines)"
    stats = {st.task: st for st in res.stats}
    kinds = {p.name: p.response_kind.value for p in run.analysis.processes}
    for name in chk.unbounded:
        st = stats[name]
        why = "not computed" if kinds.get(name) == "not_computed" else "unbounded"
        seen = ("no job completed" if st.max_response_ns is None
                else f"observed up to {format_time(st.max_response_ns)}")
        unfinished = st.jobs - st.completed
        text += (f"; {name}: analysed {why}, {seen}"
                 + (f", {unfinished} of {st.jobs} jobs unfinished" if unfinished else "")
                 + f", {st.misses} miss{'es' if st.misses != 1 else ''}")
    n = res.misses
    text += "; " + ("no deadline missed" if n == 0
                    else f"{n} deadline miss{'es' if n != 1 else ''}")
    if run.synchronous and run.implicit_deadlines and res.horizon_ns >= \
            run.taskset.hyperperiod_ns:
        text += ", as the analysis predicts"
    return text


def _round(x: Fraction) -> int:
    return math.floor(x + Fraction(1, 2))


def run_json(run: ProcessorRun) -> dict[str, Any]:
    """JSON form of one processor run (times: integer ns)."""
    res = run.result
    analysed = {p.name: p for p in run.analysis.processes}
    chk = run.check
    processes = []
    for st in res.stats:
        a = analysed[st.task]
        processes.append({
            "name": st.task,
            "jobs": st.jobs,
            "completed": st.completed,
            "misses": st.misses,
            "max_response_time_ns": st.max_response_ns,
            "mean_response_time_ns": None if st.mean_response_ns is None
            else _round(st.mean_response_ns),
            "mean_response_time_exact": None if st.mean_response_ns is None
            else str(st.mean_response_ns),
            "analysed_response_time_ns": a.response_time_ns,
            "deadline_ns": a.deadline_ns,
            "period_ns": a.period_ns,
            "offset_ns": a.offset_ns,
        })
    return {
        "name": run.processor,
        "policy": run.scheduling.value,
        "release": "synchronous" if run.synchronous else "offsets",
        "horizon_ns": res.horizon_ns,
        "horizon_is_default": run.default_horizon,
        "hyperperiod_ns": run.taskset.hyperperiod_ns,
        "end_ns": res.end_ns,
        "complete": res.complete,
        "jobs_simulated": res.jobs_simulated,
        "misses": res.misses,
        "analysis_feasible": run.analysis.feasible,
        "processes": processes,
        "cross_check": {"ok": chk.ok, "expect_equal": chk.expect_equal,
                        "problems": list(chk.problems)},
    }


# --------------------------------------------------------------------------- trace


def chrome_trace(runs: Sequence[ProcessorRun]) -> dict[str, Any]:
    """Chrome trace event JSON (:mod:`metah_py.generate.chrome`): one process track per
    processor and mode, one thread track per process in priority order, an ``X`` event
    per execution slice and instant events for releases and deadline misses."""
    events: list[dict[str, Any]] = []
    for pid, run in enumerate(runs, start=1):
        label = (f"{run.processor} ({policy_name(run.scheduling)}) - {run.app}, "
                 f"mode {run.mode}")
        names = [run.taskset.tasks[idx].name for idx in run.taskset.order]
        meta, tid_of = tracks(pid, label, names)
        events += meta
        late = {(j.task, j.job) for j in run.result.jobs if j.missed}
        for s in run.result.slices:
            events.append(slice_event(pid, tid_of[s.task], s.task, s.job, s.start_ns,
                                      s.end_ns, (s.task, s.job) in late))
        for e in run.result.events:
            events.append(instant(pid, tid_of[e.task],
                                  "miss" if e.kind is EventKind.MISS else "release",
                                  e.task, e.job, e.time_ns))
    return {"traceEvents": events, "displayTimeUnit": "ns",
            "otherData": {"generator": "metah simulate", "time_unit": "us"}}


# --------------------------------------------------------------------------- Gantt

MAX_GANTT_SLICES = 3000
"""Above this many slices the chart shows only a prefix of the simulated time."""

_TASK_COLOURS = ("#4c78a8", "#72b7b2", "#54a24b", "#eeca3b", "#b279a2", "#ff9da6",
                 "#9d755d", "#bab0ac", "#f58518", "#79706e")
_MISS = "#d62728"


def _unit(span_ns: int) -> tuple[str, int]:
    for name, size in (("s", 1_000_000_000), ("ms", 1_000_000), ("us", 1_000)):
        if span_ns >= 5 * size:
            return name, size
    return "ns", 1


def _window(run: ProcessorRun) -> int:
    res = run.result
    end = max(res.horizon_ns, max((s.end_ns for s in res.slices), default=0))
    if len(res.slices) > MAX_GANTT_SLICES:
        end = res.slices[MAX_GANTT_SLICES - 1].end_ns
    return end


def gantt_svg(runs: Sequence[ProcessorRun], title: str) -> str:
    """A Gantt chart of the runs (one panel per processor, one row per process, highest
    priority on top): execution slices, releases (up arrows), deadlines (down arrows),
    the gaps of preempted jobs (dotted), late jobs and misses in red. Deterministic SVG
    (fixed hash salt, no date, text kept as text)."""
    from matplotlib import rc_context
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    rows = sum(len(r.taskset.tasks) for r in runs) or 1
    height = 1.3 + 0.55 * rows + 1.0 * len(runs)
    with rc_context({"svg.hashsalt": "metah-py", "svg.fonttype": "none",
                     "font.family": "DejaVu Sans", "font.size": 9}):
        fig = Figure(figsize=(12, height))
        FigureCanvasSVG(fig)
        ratios = [max(1, len(r.taskset.tasks)) for r in runs] or [1]
        axes = fig.subplots(max(1, len(runs)), 1, squeeze=False,
                            gridspec_kw={"height_ratios": ratios})[:, 0]
        fig.suptitle(title, fontsize=11)
        for ax, run in zip(axes, runs, strict=False):
            _panel(ax, run)
        handles = [
            Line2D([], [], color="#333333", marker="^", linestyle="None", label="release"),
            Line2D([], [], color="#333333", marker="v", linestyle="None", label="deadline"),
            Line2D([], [], color="#777777", linestyle=":", label="preempted (waiting)"),
            Patch(facecolor=_MISS, edgecolor="#000000", hatch="//", label="late job"),
            Line2D([], [], color=_MISS, marker="X", linestyle="None", label="deadline miss"),
        ]
        fig.legend(handles=handles, loc="lower center", ncol=5, frameon=False)
        fig.tight_layout(rect=(0, 0.05, 1, 0.97))
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


def _panel(ax: Any, run: ProcessorRun) -> None:
    res = run.result
    end = _window(run)
    unit, size = _unit(end)
    order = list(run.taskset.order)
    names = [run.taskset.tasks[i].name for i in order]
    row = {n: len(names) - 1 - k for k, n in enumerate(names)}  # highest priority on top
    colour = {run.taskset.tasks[i].name: _TASK_COLOURS[i % len(_TASK_COLOURS)]
              for i in range(len(run.taskset.tasks))}
    late = {(j.task, j.job) for j in res.jobs if j.missed}
    by_job: dict[tuple[str, int], list[tuple[int, int]]] = {}
    for s in res.slices:
        if s.start_ns >= end:
            continue
        by_job.setdefault((s.task, s.job), []).append((s.start_ns, min(s.end_ns, end)))
    for (task, job), spans in by_job.items():
        y = row[task]
        bad = (task, job) in late
        ax.broken_barh([(a / size, (b - a) / size) for a, b in spans], (y - 0.3, 0.6),
                       facecolors=_MISS if bad else colour[task], edgecolor="#000000",
                       linewidth=0.6, hatch="//" if bad else None)
        for (_, b1), (a2, _) in itertools.pairwise(spans):
            ax.plot([b1 / size, a2 / size], [y, y], color="#777777", linestyle=":",
                    linewidth=1)
    rel_x: dict[str, list[float]] = {}
    dl_x: dict[str, list[float]] = {}
    for j in res.jobs:
        if j.release_ns <= end:
            rel_x.setdefault(j.task, []).append(j.release_ns / size)
        if j.deadline_ns <= end:
            dl_x.setdefault(j.task, []).append(j.deadline_ns / size)
    for task, xs in rel_x.items():
        y = row[task]
        ax.vlines(xs, y - 0.52, y - 0.34, color="#333333", linewidth=0.8)
        ax.plot(xs, [y - 0.36] * len(xs), "^", color="#333333", markersize=4)
    for task, xs in dl_x.items():
        y = row[task]
        ax.vlines(xs, y + 0.34, y + 0.52, color="#333333", linewidth=0.8)
        ax.plot(xs, [y + 0.36] * len(xs), "v", color="#333333", markersize=4)
    misses = [e for e in res.events if e.kind is EventKind.MISS and e.time_ns <= end]
    if misses:
        ax.plot([e.time_ns / size for e in misses], [row[e.task] + 0.45 for e in misses],
                "X", color=_MISS, markersize=8)
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(list(reversed(names)))
    ax.set_ylim(-0.7, len(names) - 0.3)
    ax.set_xlim(0, end / size)
    ax.set_xlabel(f"time ({unit})")
    ax.grid(axis="x", color="#dddddd", linewidth=0.6)
    ax.set_axisbelow(True)
    shown = "" if end >= res.horizon_ns else f"; first {format_time(end)} shown"
    n_miss = res.misses
    ax.set_title(f"{run.processor} ({policy_name(run.scheduling)}), {run.app} mode "
                 f"{run.mode}: {res.jobs_simulated} jobs, "
                 f"{n_miss} deadline miss{'es' if n_miss != 1 else ''}{shown}",
                 fontsize=10, color=_MISS if n_miss else "#000000", loc="left")
