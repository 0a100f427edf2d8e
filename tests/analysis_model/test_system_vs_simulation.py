"""System level, end to end: random ``.mh`` models (printed, parsed, validated, analysed)
against the simulator fed with task sets this test builds itself from the model text's
numbers (its own overhead formula), so the wiring and the analysis are both checked.

Synchronous release, implicit deadlines: under fixed priority the analysed worst response
equals the simulated one over the hyperperiod; under EDF a deadline is missed in
simulation iff the analysis says infeasible (Liu & Layland 1973; Baruah et al. 1990).
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.simulate import simulate
from metah_py.analysis.system import analyse_system
from metah_py.analysis.taskset import Policy, Task, TaskSet
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.validate import validate

US = 1_000
PERIODS = [2_000, 3_000, 4_000, 5_000, 6_000, 8_000, 10_000, 12_000, 20_000]  # us
POLICY = {"rate_monotonic": Policy.RATE_MONOTONIC, "edf": Policy.EDF,
          "deadline_monotonic": Policy.DEADLINE_MONOTONIC}


@st.composite
def models(draw: st.DrawFn) -> tuple[str, str, int, int, list[tuple[str, int, int]]]:
    sched = draw(st.sampled_from(list(POLICY)))
    cs = draw(st.integers(0, 30))
    disp = draw(st.integers(0, 30))
    n = draw(st.integers(1, 5))
    procs = []
    for i in range(n):
        period = draw(st.sampled_from(PERIODS))
        wcet = draw(st.integers(1, period // 3))
        procs.append((f"p{i}", period, wcet))
    lines = ["processor cpu is", f"  scheduling => {sched};",
             f"  context_switch => {cs} us;", f"  dispatch_overhead => {disp} us;",
             "end cpu;"]
    for name, period, wcet in procs:
        lines += [f"process {name} is", "attributes", f"  period => {period} us;",
                  f"  execution_time => {wcet} us;", f"end {name};"]
    lines += ["application app is", "  processes " + ", ".join(p[0] for p in procs) + ";",
              "  on cpu;", "end app;"]
    return "\n".join(lines) + "\n", sched, cs, disp, procs


@settings(max_examples=120, deadline=None)
@given(models())
def test_analysis_matches_simulation(model: tuple[str, str, int, int,
                                                  list[tuple[str, int, int]]]) -> None:
    text, sched, cs, disp, procs = model
    diags = Diagnostics()
    system = load_text(text, "<random>", diags)
    assert system is not None and not diags.has_errors
    assert not [d for d in validate(system) if d.severity.value == "error"]
    (cpu,) = analyse_system(system).applications[0].modes[0].processors
    tasks = tuple(Task(name, period * US, period * US, wcet * US + (2 * cs + disp) * US)
                  for name, period, wcet in procs)
    sim = simulate(TaskSet(tasks, POLICY[sched]), record=False)
    if POLICY[sched] is Policy.EDF:
        assert cpu.feasible == (sim.misses == 0)
        return
    for pr in cpu.processes:
        stats = sim.of(pr.name)
        assert pr.effective_execution_time_ns == next(t.cost_ns for t in tasks
                                                      if t.name == pr.name)
        if pr.response_time_ns is not None and pr.response_time_ns <= pr.period_ns:
            assert stats.max_response_ns == pr.response_time_ns, pr.name
        else:  # the analysis says it can miss: the synchronous schedule shows it
            assert stats.misses > 0, pr.name
    assert cpu.feasible == (sim.misses == 0)
