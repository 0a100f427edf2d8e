"""A run's report: JSON (``"schema": "metah-run/1"``, times as integer ``*_ns``) and the
text ``metah run`` prints (per process: jobs, misses, overruns, measured execution time,
release lateness, response time beside the analysed worst case, then the verdict)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from metah_py.runtime.changes import ChangeRun
from metah_py.runtime.monitor import ConnectionStats, ProcessStats, fmt_ns

if TYPE_CHECKING:
    from metah_py.runtime.api import RunResult

__all__ = ["SCHEMA", "render_text", "result_json"]

SCHEMA = "metah-run/1"


def _process(p: ProcessStats) -> dict[str, Any]:
    return {
        "name": p.name,
        "processor": p.processor,
        "period_ns": p.period_ns,
        "deadline_ns": p.deadline_ns,
        "priority": p.priority,
        "jobs": p.jobs,
        "completed": p.completed,
        "misses": p.misses,
        "overruns": p.overruns,
        "skipped": p.skipped,
        "aborted": p.aborted,
        "restarts": p.restarts,
        "exceptions": p.exceptions,
        "stale_jobs": p.stale_jobs,
        "overwritten_jobs": p.overwritten_jobs,
        "declared_execution_time_ns": p.declared_exec_ns,
        "execution_time_max_ns": p.exec_max_ns,
        "execution_time_p99_ns": p.exec_p99_ns,
        "release_lateness_p50_ns": p.lateness_p50_ns,
        "release_lateness_p99_ns": p.lateness_p99_ns,
        "release_lateness_max_ns": p.lateness_max_ns,
        "response_time_max_ns": p.response_max_ns,
        "response_time_p99_ns": p.response_p99_ns,
        "analysed_response_time_ns": p.analysed_response_ns,
        "overhead_max_ns": p.overhead_max_ns,
        "overhead_p99_ns": p.overhead_p99_ns,
        "charged_overhead_ns": p.charged_overhead_ns,
        "nodes": [{"name": n.name, "declared_ns": n.declared_ns, "runs": n.runs,
                   "max_ns": n.max_ns, "p99_ns": n.p99_ns} for n in p.nodes],
    }


def _connection(c: ConnectionStats) -> dict[str, Any]:
    return {
        "connection": c.label,
        "timing": c.timing,
        "kind": c.kind,
        "reads": c.reads,
        "min_age_ns": c.min_age_ns,
        "max_age_ns": c.max_age_ns,
        "analysed_min_age_ns": c.analysed_min_age_ns,
        "analysed_max_age_ns": c.analysed_max_age_ns,
        "violations": c.violations,
        "stale": c.stale,
        "dropped": c.dropped,
    }


def _change(t: int, mode: str, c: ChangeRun | None) -> dict[str, Any]:
    """One executed switch: its instant and mode, and (``docs/runtime.md`` "The report")
    the measured change against the analysed one."""
    out: dict[str, Any] = {"time_ns": t, "mode": mode}
    if c is None:
        return out
    out.update({
        "from": c.src,
        "request_ns": c.request_ns,
        "protocol": c.protocol,
        "transition": c.transition,
        "verdict": c.verdict,
        "latency_ns": c.latency_ns,
        "analysed_latency_ns": c.analysed_latency_ns,
        "processors": [{"name": p.processor, "offset_ns": p.offset_ns,
                        "latency_ns": p.latency_ns,
                        "analysed_latency_ns": p.analysed_latency_ns, "verdict": p.verdict}
                       for p in c.processors],
        "processes": [{"name": x.process, "processor": x.processor, "role": x.role,
                       "jobs": x.jobs, "unfinished": x.unfinished,
                       "transient_response_max_ns": x.response_max_ns,
                       "analysed_transient_response_ns": x.analysed_ns}
                      for x in c.processes],
    })
    return out


def result_json(r: RunResult) -> dict[str, Any]:
    s = r.stats
    return {
        "schema": SCHEMA,
        "model": r.app.model,
        "application": r.app.name,
        "mode": r.mode,
        "isolation": r.isolation,
        "clock": r.clock,
        "scheduling": r.scheduling,
        "synthetic": r.synthetic,
        "duration_ns": r.duration_ns,
        "wall_time_ns": r.wall_ns,
        "cores": [{"processor": p, "core": c} for p, c in r.cores],
        "mode_changes": [_change(t, m, c) for (t, m), c in zip(
            r.mode_changes, list(r.changes) + [None] * (len(r.mode_changes) - len(r.changes)),
            strict=True)],
        "processes": [_process(p) for p in s.processes],
        "connections": [_connection(c) for c in s.connections],
        "findings": [{"kind": f.kind, "subject": f.subject, "message": f.message,
                      "measured_ns": f.measured_ns, "model_ns": f.model_ns}
                     for f in s.findings],
        "notes": list(s.notes),
        "warnings": list(r.warnings),
        "notices": list(r.notices),
        "within_analysis": s.ok,
        "exit_status": r.exit_status,
        **r.extra,
    }


def _how(r: RunResult) -> str:
    if r.isolation == "process" and r.clock == "virtual":
        how = "fully preemptive, virtual clock"
    elif r.isolation == "process":
        how = f"one OS process per rate group, {r.scheduling}"
    else:
        how = "one interpreter, preemption between nodes"
        if r.clock == "virtual":
            how += ", virtual clock"
        else:
            how += f", {r.scheduling}"
    cores = ", ".join(f"{p} on core {c}" for p, c in r.cores)
    if cores:
        how += f", {cores}"
    load = {"worst": "synthetic worst-case load", "random": "synthetic load drawn in "
            "best .. worst"}.get(r.synthetic or "", "node implementations")
    return (f"application {r.app.name} ({r.app.model}), mode {r.mode}, "
            f"--isolation {r.isolation} ({how}); {fmt_ns(r.duration_ns)} of {load}")


def _table(ps: tuple[ProcessStats, ...]) -> list[str]:
    head = ["process", "jobs", "miss", "overrun", "exec max", "exec p99", "declared",
            "late p50", "late p99", "late max", "resp max", "analysed", "deadline"]
    rows = [head]
    for p in ps:
        analysed = ("unbounded" if p.analysed_known and p.analysed_response_ns is None
                    else fmt_ns(p.analysed_response_ns))
        rows.append([p.name, str(p.jobs), str(p.misses) if not p.misses else f"{p.misses}!",
                     str(p.overruns) if not p.overruns else f"{p.overruns}!",
                     fmt_ns(p.exec_max_ns), fmt_ns(p.exec_p99_ns), fmt_ns(p.declared_exec_ns),
                     fmt_ns(p.lateness_p50_ns), fmt_ns(p.lateness_p99_ns),
                     fmt_ns(p.lateness_max_ns), fmt_ns(p.response_max_ns), analysed,
                     fmt_ns(p.deadline_ns)])
    from metah_py.analysis.render import text_table

    return text_table(rows, "  ")


def _change_text(t: int, mode: str, c: ChangeRun | None) -> list[str]:
    if c is None or c.protocol == "synchronous":
        return [f"  mode change to {mode} at {fmt_ns(t)}"]
    lat = ("not complete within the run" if c.latency_ns is None
           else f"latency {fmt_ns(c.latency_ns)}")
    head = (f"  mode change {c.transition} requested at {fmt_ns(c.request_ns)}: {lat} "
            f"(analysed {fmt_ns(c.analysed_latency_ns)}, {(c.verdict or '').replace('_', ' ')})")
    offs = ", ".join(f"+ {fmt_ns(p.offset_ns)} on {p.processor}" for p in c.processors)
    out = [head, f"    new processes first released at the request {offs}"]
    rows = [f"{x.process} ({x.role}) {fmt_ns(x.response_max_ns)} / {fmt_ns(x.analysed_ns)}"
            for x in c.processes]
    if rows:
        out.append("    transient responses (measured / analysed): " + ", ".join(rows))
    return out


def render_text(r: RunResult) -> str:
    s = r.stats
    lines = [f"metah run: {_how(r)}"]
    lines += [f"  warning: {w}" for w in r.warnings]
    by_cpu: dict[str, list[ProcessStats]] = {}
    for p in s.processes:
        by_cpu.setdefault(p.processor, []).append(p)
    for cpu, ps in by_cpu.items():
        pol = r.app.processor(cpu).scheduling.replace("_", " ")
        lines.append(f"Processor {cpu} ({pol})")
        lines += _table(tuple(sorted(ps, key=lambda p: (p.priority or 0, p.name))))
    changes = list(r.changes) + [None] * (len(r.mode_changes) - len(r.changes))
    for (t, m), ch in zip(r.mode_changes, changes, strict=True):
        lines += _change_text(t, m, ch)
    conn = [c for c in s.connections if c.reads or c.dropped or c.violations]
    if conn:
        lines.append("Connections (measured ages vs analysed):")
        for c in conn:
            if c.kind == "event data":
                lines.append(f"  {c.label} [{c.timing}, events]: {c.reads} delivered, "
                             f"{c.dropped} dropped")
                continue
            ages = (f"ages {fmt_ns(c.min_age_ns)} .. {fmt_ns(c.max_age_ns)} (analysed "
                    f"{fmt_ns(c.analysed_min_age_ns)} .. {fmt_ns(c.analysed_max_age_ns)})")
            tail = "" if not c.stale else f", {c.stale} stale"
            if c.violations:
                tail += f", {c.violations} OUTSIDE THE ANALYSIS"
            lines.append(f"  {c.label} [{c.timing}]: {c.reads} reads, {ages}{tail}")
    lines += [f"  note: {n}" for n in s.notes]
    if s.ok:
        lines.append("Verdict: measured within the analysis "
                     f"({sum(p.jobs for p in s.processes)} jobs, 0 misses, 0 overruns)")
    else:
        n = len(s.findings)
        lines.append(f"Verdict: {n} figure{'s' if n != 1 else ''} exceeded the model:")
        lines += [f"  - {f.message}" for f in s.findings]
    return "\n".join(lines) + "\n"
