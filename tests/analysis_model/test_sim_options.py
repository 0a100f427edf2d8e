"""``metah simulate`` options (``--exec``, ``--releases``, ``--seed``) and simulated flows
against the analysis.

Property: random small models (the dataflow strategy: one or two processors, every
policy, offsets, deadlines around the period, data and event data connections of the
three timings, a flow along the chain) simulated under every option: every observed
response is at most the analysed one, and, with periodic releases, every observed flow
latency and data age is at most the analysed bound; the product's cross-check agrees.
"""

from __future__ import annotations

import json
import os
from itertools import pairwise
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from metah_py.analysis.simulate import simulate
from metah_py.analysis.simulation import SimOptions, all_modes, simulate_system
from metah_py.analysis.system import analyse_system
from metah_py.analysis.taskset import Policy, Task, TaskSet
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.validate import validate
from tests.analysis_model.portsim import default_horizon
from tests.analysis_model.test_dataflow_sim import Model, models

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "100")) // 4
ROOT = Path(__file__).resolve().parents[2]
ROBOT = str(ROOT / "models" / "multimode_robot.mh")

OPTIONS = [SimOptions(), SimOptions("best"), SimOptions("random", seed=1),
           SimOptions("worst", "sporadic", seed=2), SimOptions("random", "sporadic", seed=3)]


@settings(max_examples=max(EXAMPLES, 1), deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(models(), st.integers(0, 3))
def test_every_option_stays_within_the_analysis(m: Model, seed: int) -> None:
    judge(m, seed)


@settings(max_examples=max(EXAMPLES // 2, 1), deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(models(sizes=(2, 3), focus=True), st.integers(0, 3))
def test_event_queues_and_losses_stay_within_the_analysis(m: Model, seed: int) -> None:
    """Event data, large consumer offsets, queues of 1 or 2 under every overflow policy."""
    judge(m, seed)


def judge(m: Model, seed: int) -> None:
    """Simulate ``m`` under every option (seeds shifted by ``seed``) and check it."""
    diags = Diagnostics()
    system = load_text(m.text, "<random>", diags)
    assert system is not None and not diags.has_errors, diags
    assume(not [d for d in validate(system) if d.severity.value == "error"])
    report = analyse_system(system)
    (mode,) = report.applications[0].modes
    assume(mode.feasible)
    # long enough for the flow's job chains to complete after the offsets
    horizon = default_horizon(m.procs, len(m.conns))
    for base in OPTIONS:
        opts = SimOptions(base.execution, base.releases, base.seed + 10 * seed)
        (mruns,) = simulate_system(system, all_modes(system), horizon, report=report,
                                   options=opts)
        flows = 0
        for run in mruns.runs:
            analysed = {p.name: p.response_time_ns for p in run.analysis.processes}
            # responses exact for the declared offset pattern do not bound releases that
            # drift from it: the cross-check has nothing to compare there
            method = getattr(getattr(getattr(run.analysis, "offsets", None), "method",
                                     None), "value", "synchronous")
            drifted = opts.releases == "sporadic" and method in ("exact_simulation",
                                                                  "offset_transactions")
            if drifted:
                assert set(run.check.unbounded) == {s.task for s in run.result.stats}
            for stat in run.result.stats if not drifted else ():
                bound = analysed[stat.task]
                assert bound is not None
                assert stat.completed == stat.jobs, (opts, stat)
                assert stat.max_response_ns is None or stat.max_response_ns <= bound, (
                    opts, stat, bound)
            for fo in run.flows:
                flows += 1
                assert fo.compared == (opts.releases == "periodic") or not fo.compared
                if fo.compared:
                    assert fo.chains > 0
                    for obs, bound in ((fo.observed_latency_max_ns, fo.analysed_latency_ns),
                                       (fo.observed_age_max_ns, fo.analysed_age_ns)):
                        assert obs is None or bound is None or obs <= bound, (opts, fo)
            assert run.check.ok, (opts, run.check.problems)
            assert run.check.expect_equal is False or opts.is_default
        assert flows == 1  # the chain's flow is observed (on its last process's processor)


def _two_tasks() -> TaskSet:
    return TaskSet((Task("a", 10, 10, 4, 0, 1), Task("b", 15, 15, 5, 0, 2)),
                   Policy.RATE_MONOTONIC)


def test_draws_are_seeded_integers_within_best_and_worst() -> None:
    ts = _two_tasks()
    cost, gap = SimOptions("random", "sporadic", seed=7).draws(ts, "x")
    assert cost is not None and gap is not None
    costs = [cost(i, k) for i in range(2) for k in range(200)]
    assert all(isinstance(c, int) for c in costs)
    assert set(costs[:200]) == {1, 2, 3, 4} and set(costs[200:]) == {2, 3, 4, 5}
    gaps = [gap(0, k) for k in range(200)]
    assert min(gaps) == 10 and max(gaps) <= 20 and len(set(gaps)) > 3
    # a job's draw does not depend on the order of the questions
    cost2, _ = SimOptions("random", "sporadic", seed=7).draws(ts, "x")
    assert cost2 is not None
    assert [cost2(1, k) for k in range(200)] == costs[200:]
    cost3, _ = SimOptions("random", seed=8).draws(ts, "x")
    assert cost3 is not None and [cost3(0, k) for k in range(200)] != costs[:200]


def test_sporadic_releases_keep_the_minimum_inter_arrival() -> None:
    ts = _two_tasks()
    _, gap = SimOptions(releases="sporadic", seed=3).draws(ts, "s")
    res = simulate(ts, 600, inter_arrival=gap)
    for name in ("a", "b"):
        arrivals = sorted(j.release_ns for j in res.jobs if j.task == name)
        period = 10 if name == "a" else 15
        steps = [y - x for x, y in pairwise(arrivals)]
        assert min(steps) == period and max(steps) > period
    assert res.of("a").jobs < 60


def test_cli_options_json_and_determinism(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["simulate", ROBOT, "--format", "json", "--exec", "random", "--seed", "5",
            "--horizon", "1 s"]
    assert main(args) == 0
    first = capsys.readouterr().out
    assert main(args) == 0
    assert capsys.readouterr().out == first
    doc = json.loads(first)
    assert doc["options"] == {"exec": "random", "releases": "periodic", "seed": 5}
    nav = doc["applications"][0]["processors"][0]
    (flow,) = nav["flows"]
    assert flow["name"] == "obstacle_reaction" and flow["compared"]
    assert flow["chains"] > 10
    assert flow["observed_latency_max_ns"] <= flow["analysed_latency_ns"]
    assert flow["observed_age_max_ns"] <= flow["analysed_age_ns"]
    assert all(p["max_response_time_ns"] <= p["analysed_response_time_ns"]
               for p in nav["processes"])
    assert not nav["cross_check"]["expect_equal"]
    assert main([*args[:-4], "--seed", "6", "--horizon", "1 s"]) == 0
    assert capsys.readouterr().out != first


def test_cli_default_attains_the_flow_bound(capsys: pytest.CaptureFixture[str]) -> None:
    """All delayed hops, worst case, periodic: the analysed reaction is exact and the
    simulation reaches it; the JSON keeps its keys and says the default options."""
    assert main(["simulate", ROBOT, "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["options"] == {"exec": "worst", "releases": "periodic", "seed": 0}
    nav = doc["applications"][0]["processors"][0]
    (flow,) = nav["flows"]
    assert flow["observed_latency_max_ns"] == flow["analysed_latency_ns"]
    assert flow["observed_age_max_ns"] == flow["analysed_age_ns"]


def test_cli_best_case_and_sporadic_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", ROBOT, "--exec", "best"]) == 0
    out = capsys.readouterr().out
    assert "best-case execution times, seed 0" in out
    assert "Flows (observed maximum, analysed bound):" in out
    assert main(["simulate", ROBOT, "--releases", "sporadic", "--seed", "4",
                 "--horizon", "1 s"]) == 0
    out = capsys.readouterr().out
    assert "sporadic releases (inter-arrival >= period), seed 4" in out
    assert "not compared (sporadic releases" in out
    assert "Cross-check: observed <= analysed" in out


def test_cli_bad_option_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", ROBOT, "--exec", "average"]) == 2
    assert "invalid choice: 'average'" in capsys.readouterr().err
