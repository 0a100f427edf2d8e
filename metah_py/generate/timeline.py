"""Renderings of simulated schedules (:mod:`metah_py.analysis.simulation`): the
cross-check in one sentence, the JSON form of a run, a Gantt chart (SVG, like the paper's
Figure 8) and a Chrome trace (JSON, opens in Perfetto). Results in, strings out.
"""

from __future__ import annotations

import io
import itertools
import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from metah_py.analysis.render import policy_name
from metah_py.analysis.simulate import EventKind
from metah_py.analysis.simulation import ProcessorRun
from metah_py.generate.chrome import instant, slice_event, tracks, us
from metah_py.lang.times import format_time

__all__ = [
    "check_summary",
    "chrome_trace",
    "gantt_svg",
    "run_json",
]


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
    compared = [f for f in run.flows if f.compared]
    if compared:
        text += (f"; observed latency and data age <= analysed for {len(compared)} "
                 f"flow{'s' if len(compared) != 1 else ''}")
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
        "flows": [{
            "name": f.name,
            "chains": f.chains,
            "observed_latency_max_ns": f.observed_latency_max_ns,
            "analysed_latency_ns": f.analysed_latency_ns,
            "observed_age_max_ns": f.observed_age_max_ns,
            "analysed_age_ns": f.analysed_age_ns,
            "compared": f.compared,
            "note": f.note,
        } for f in run.flows],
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
        for t, text in run.marks:  # mode changes: process-wide instants
            events.append({"name": text, "cat": "mode_change", "ph": "i", "s": "p",
                           "pid": pid, "tid": 0, "ts": us(t), "args": {"time_ns": t}})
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
    for k, (t, text) in enumerate(run.marks):  # mode changes: labelled vertical lines
        if t <= end:
            ax.axvline(t / size, color="#9467bd", linestyle="--", linewidth=1)
            ax.text(t / size, len(names) - 0.45 - 0.3 * (k % 3), f" {text}",
                    color="#9467bd", fontsize=7, va="bottom")
    ax.set_xlabel(f"time ({unit})")
    ax.grid(axis="x", color="#dddddd", linewidth=0.6)
    ax.set_axisbelow(True)
    shown = "" if end >= res.horizon_ns else f"; first {format_time(end)} shown"
    n_miss = res.misses
    ax.set_title(f"{run.processor} ({policy_name(run.scheduling)}), {run.app} mode "
                 f"{run.mode}: {res.jobs_simulated} jobs, "
                 f"{n_miss} deadline miss{'es' if n_miss != 1 else ''}{shown}",
                 fontsize=10, color=_MISS if n_miss else "#000000", loc="left")
