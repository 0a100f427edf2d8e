"""Renderings of simulated schedules (:mod:`metah_py.analysis.simulation`): the
cross-check in one sentence, the JSON form of a run, a Gantt chart (SVG, like the paper's
Figure 8) and a Chrome trace (JSON, opens in Perfetto). Results in, strings out.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any
from xml.sax.saxutils import escape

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


_ROW = 36  # px per process row
_PANEL_HEAD = 34  # panel title
_AXIS = 40  # tick labels and the axis title under a panel
_WIDTH = 1200


def _nice_step(span: Fraction) -> Fraction:
    """A tick step of 1, 2 or 5 times a power of ten giving 4 to 10 ticks over ``span``."""
    step = Fraction(1)
    while span / step > 10:
        step *= 10
    while span / step < 4 and step > Fraction(1, 10**9):
        step /= 10
    for m in (1, 2, 5, 10):
        if span / (step * m) <= 10:
            return step * m
    return step * 10  # pragma: no cover - the loop above returns


def _num(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".")


def _tick_label(v: Fraction) -> str:
    if v.denominator == 1:
        return str(v.numerator)
    return f"{float(v):g}"


def gantt_svg(runs: Sequence[ProcessorRun], title: str) -> str:
    """A Gantt chart of the runs (one panel per processor, one row per process, highest
    priority on top): execution slices, releases (up arrows), deadlines (down arrows),
    the gaps of preempted jobs (dotted), late jobs and misses in red, mode-change marks.
    Written as SVG directly (no plotting library: a report of many modes drew its charts
    in seconds); deterministic, text kept as text, every id local to the chart."""
    names_all = [run.taskset.tasks[i].name for run in runs for i in run.taskset.order]
    left = 24 + 7 * max((len(n) for n in names_all), default=4)
    plot_w = _WIDTH - left - 30
    y = 48
    body: list[str] = []
    for run in runs:
        y = _panel(body, run, left, plot_w, y)
    legend_y = y + 10
    height = legend_y + 30
    out = [
        '<?xml version="1.0" encoding="utf-8" standalone="no"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_WIDTH}" height="{height}" '
        f'viewBox="0 0 {_WIDTH} {height}" font-family="DejaVu Sans, sans-serif" '
        'font-size="12">',
        "<defs>",
        '<pattern id="late" patternUnits="userSpaceOnUse" width="6" height="6">'
        f'<rect width="6" height="6" fill="{_MISS}"/>'
        '<path d="M0,6 L6,0" stroke="#000000" stroke-width="0.8"/></pattern>',
        '<path id="up" d="M-4,4 L0,-3 L4,4 Z" fill="#333333"/>',
        '<path id="down" d="M-4,-4 L0,3 L4,-4 Z" fill="#333333"/>',
        f'<path id="miss" d="M-4,-4 L4,4 M-4,4 L4,-4" stroke="{_MISS}" '
        'stroke-width="2.5"/>',
        "</defs>",
        f'<rect width="{_WIDTH}" height="{height}" fill="#ffffff"/>',
        f'<text x="{_WIDTH // 2}" y="24" text-anchor="middle" font-size="15">'
        f"{escape(title)}</text>",
        *body,
        *_legend(legend_y),
        "</svg>",
        "",
    ]
    return "\n".join(out)


def _legend(y: int) -> list[str]:
    x = 220
    items = []
    for key, label in (("release", "release"), ("deadline", "deadline"),
                       ("gap", "preempted (waiting)"), ("late", "late job"),
                       ("miss", "deadline miss")):
        if key == "release":
            mark = f'<use href="#up" x="{x}" y="{y}"/>'
        elif key == "deadline":
            mark = f'<use href="#down" x="{x}" y="{y}"/>'
        elif key == "gap":
            mark = (f'<line x1="{x - 10}" y1="{y}" x2="{x + 10}" y2="{y}" '
                    'stroke="#777777" stroke-dasharray="2,2"/>')
        elif key == "late":
            mark = (f'<rect x="{x - 10}" y="{y - 6}" width="20" height="12" '
                    'fill="url(#late)" stroke="#000000" stroke-width="0.6"/>')
        else:
            mark = f'<use href="#miss" x="{x}" y="{y}"/>'
        items.append(mark)
        items.append(f'<text x="{x + 16}" y="{y + 4}">{label}</text>')
        x += 30 + 8 * len(label)
    return items


def _panel(out: list[str], run: ProcessorRun, left: int, plot_w: int, top: int) -> int:
    """Draws one processor's panel from ``top``; returns the y below it."""
    res = run.result
    end = max(_window(run), 1)
    unit, size = _unit(end)
    order = list(run.taskset.order)
    names = [run.taskset.tasks[i].name for i in order]
    n_rows = max(1, len(names))
    row_y = {n: top + _PANEL_HEAD + _ROW * k + _ROW // 2 for k, n in enumerate(names)}
    colour = {run.taskset.tasks[i].name: _TASK_COLOURS[i % len(_TASK_COLOURS)]
              for i in range(len(run.taskset.tasks))}
    plot_top = top + _PANEL_HEAD
    plot_h = _ROW * n_rows

    def x_of(t_ns: int) -> str:
        return _num(left + plot_w * t_ns / end)

    n_miss = res.misses
    shown = "" if end >= res.horizon_ns else f"; first {format_time(end)} shown"
    out.append(f'<text x="{left}" y="{top + 22}" font-size="13" '
               f'fill="{_MISS if n_miss else "#000000"}">'
               f"{escape(f'{run.processor} ({policy_name(run.scheduling)}), {run.app} mode ')}"
               f"{escape(f'{run.mode}: {res.jobs_simulated} jobs, ')}"
               f"{n_miss} deadline miss{'es' if n_miss != 1 else ''}{escape(shown)}</text>")
    out.append(f'<rect x="{left}" y="{plot_top}" width="{plot_w}" height="{plot_h}" '
               'fill="none" stroke="#000000" stroke-width="0.8"/>')
    span = Fraction(end, size)
    step = _nice_step(span)
    tick = Fraction(0)
    while tick <= span:
        tx = _num(left + plot_w * float(tick / span))
        out.append(f'<line x1="{tx}" y1="{plot_top}" x2="{tx}" y2="{plot_top + plot_h}" '
                   'stroke="#dddddd" stroke-width="0.6"/>')
        out.append(f'<text x="{tx}" y="{plot_top + plot_h + 16}" text-anchor="middle" '
                   f'font-size="11">{_tick_label(tick)}</text>')
        tick += step
    out.append(f'<text x="{left + plot_w // 2}" y="{plot_top + plot_h + 34}" '
               f'text-anchor="middle">time ({unit})</text>')
    for n in names:
        out.append(f'<text x="{left - 8}" y="{row_y[n] + 4}" text-anchor="end">'
                   f"{escape(n)}</text>")
    late = {(j.task, j.job) for j in res.jobs if j.missed}
    by_job: dict[tuple[str, int], list[tuple[int, int]]] = {}
    for s in res.slices:
        if s.start_ns >= end:
            continue
        by_job.setdefault((s.task, s.job), []).append((s.start_ns, min(s.end_ns, end)))
    for (task, job), spans in by_job.items():
        ry = row_y[task]
        fill = "url(#late)" if (task, job) in late else colour[task]
        for a, b in spans:
            w = _num(max(plot_w * (b - a) / end, 0.5))
            out.append(f'<rect x="{x_of(a)}" y="{ry - 9}" width="{w}" height="18" '
                       f'fill="{fill}" stroke="#000000" stroke-width="0.6">'
                       f"<title>{escape(task)} #{job}: {escape(format_time(a))} .. "
                       f"{escape(format_time(b))}</title></rect>")
        for (_, b1), (a2, _) in itertools.pairwise(spans):
            out.append(f'<line x1="{x_of(b1)}" y1="{ry}" x2="{x_of(a2)}" y2="{ry}" '
                       'stroke="#777777" stroke-dasharray="2,2"/>')
    for j in res.jobs:
        ry = row_y[j.task]
        if j.release_ns <= end:
            out.append(f'<use href="#up" x="{x_of(j.release_ns)}" y="{ry + 14}"/>')
        if j.deadline_ns <= end:
            out.append(f'<use href="#down" x="{x_of(j.deadline_ns)}" y="{ry - 14}"/>')
    for e in res.events:
        if e.kind is EventKind.MISS and e.time_ns <= end:
            out.append(f'<use href="#miss" x="{x_of(e.time_ns)}" y="{row_y[e.task] - 11}">'
                       f"<title>deadline miss {escape(e.task)} #{e.job}</title></use>")
    for k, (t, text) in enumerate(run.marks):  # mode changes: labelled vertical lines
        if t <= end:
            out.append(f'<line x1="{x_of(t)}" y1="{plot_top}" x2="{x_of(t)}" '
                       f'y2="{plot_top + plot_h}" stroke="#9467bd" stroke-dasharray="5,3"/>')
            out.append(f'<text x="{x_of(t)}" y="{plot_top + 10 + 10 * (k % 3)}" '
                       f'fill="#9467bd" font-size="9"> {escape(text)}</text>')
    return plot_top + plot_h + _AXIS + 14
