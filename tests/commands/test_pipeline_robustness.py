"""Every command on random plausible models: never an internal error, and the outputs
agree with each other (exit status = verdict, no MISS row on a feasible processor, the
simulator never contradicts the analysis).

The models are written as text the way a user would write them: one or two processors
of any policy with overheads, processes with periods, deadlines, offsets, execution
times or nodes, connections of every kind and timing, modes and flows. Many are
rejected by validation (an immediate connection across periods, say); those must be
rejected with located errors (exit 1), never crash.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.cli import main

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 5 or 1
TIMES = ["1 ms", "2 ms", "3 ms", "5 ms", "10 ms", "20 ms", "25 ms", "50 ms"]
EXECS = ["0 ms", "100 us", "500 us", "1 ms", "2 ms", "4 ms", "300 us .. 1 ms"]
POLICIES = ["rate_monotonic", "deadline_monotonic", "fixed_priority", "edf"]


@st.composite
def model_text(draw: st.DrawFn) -> str:
    n_cpu = draw(st.integers(1, 2))
    n = draw(st.integers(1, 5))
    out = ["type T;", ""]
    policy = [draw(st.sampled_from(POLICIES)) for _ in range(n_cpu)]
    cpu_of = [draw(st.integers(0, n_cpu - 1)) for _ in range(n)]
    rising = draw(st.booleans())  # priorities along the chain or against it
    for c in range(n_cpu):
        out.append(f"processor cpu{c} is")
        out.append(f"  scheduling => {policy[c]};")
        if draw(st.booleans()):
            out.append(f"  context_switch => {draw(st.sampled_from(['0 us', '10 us']))};")
        out.append(f"end cpu{c};")
        out.append("")
    kinds = [draw(st.sampled_from(["data", "event data"])) for _ in range(n)]
    for i in range(n):
        out.append(f"process p{i} is")
        out.append(f"  o : out {kinds[i]} T;")
        if i > 0:
            out.append(f"  i : in {kinds[i - 1]} T;")
        out.append("attributes")
        period = draw(st.sampled_from(TIMES))
        out.append(f"  period => {period};")
        if draw(st.booleans()):
            out.append(f"  deadline => {draw(st.sampled_from(TIMES))};")
        if draw(st.integers(0, 3)) == 0:
            out.append(f"  offset => {draw(st.sampled_from(['0 ms', '1 ms', '2 ms']))};")
        if draw(st.booleans()):
            out.append(f"  execution_time => {draw(st.sampled_from(EXECS))};")
        else:
            nodes = ", ".join(f"n{k} => {draw(st.sampled_from(EXECS))}"
                              for k in range(draw(st.integers(1, 3))))
            out.append(f"  nodes => ({nodes});")
        if policy[cpu_of[i]] == "fixed_priority":
            out.append(f"  priority => {i + 1 if rising else n - i};")
        out.append(f"end p{i};")
        out.append("")
    out.append("application app is")
    out.append(f"  processes {', '.join(f'p{i}' for i in range(n))};")
    if n > 1:
        out.append("  connections")
        for i in range(1, n):
            props = [f"timing => {draw(st.sampled_from(['delayed', 'immediate', 'sampled']))};"]
            if kinds[i - 1] == "event data" and draw(st.booleans()):
                props.append(f"queue_size => {draw(st.integers(1, 4))};")
                props.append(f"overflow => "
                             f"{draw(st.sampled_from(['drop_oldest', 'drop_newest', 'error']))};")
            out.append(f"    p{i - 1}.o -> p{i}.i {{ {' '.join(props)} }};")
    for i in range(n):
        out.append(f"  on cpu{cpu_of[i]} (p{i});")
    if draw(st.booleans()):
        out.append("  modes")
        for m in range(draw(st.integers(1, 2))):
            active = draw(st.lists(st.integers(0, n - 1), min_size=1, unique=True))
            out.append(f"    {'initial ' if m == 0 else ''}mode m{m} is")
            out.append(f"      processes {', '.join(f'p{i}' for i in sorted(active))};")
            out.append(f"    end m{m};")
    if n > 1 and draw(st.booleans()):
        first = draw(st.integers(0, n - 2))
        last = draw(st.integers(first + 1, n - 1))
        steps = ", ".join(f"p{i}.o -> p{i + 1}.i" for i in range(first, last))
        req = f"latency => {draw(st.sampled_from(TIMES))};"
        out.append("  flows")
        out.append(f"    flow f : {steps} {{ {req} }};")
    out.append("end app;")
    return "\n".join(out) + "\n"


def run(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(text=model_text())
def test_every_command_on_plausible_models(text: str, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "m.mh"
    path.write_text(text, encoding="utf-8")
    rc, out, err = run(capsys, "check", path)
    assert rc in (0, 1), err
    if rc == 1:
        for cmd in (["analyze", path], ["simulate", path], ["gen", "dot", path, "-o",
                                                            tmp_path / "d"]):
            rc2, _, err2 = run(capsys, *cmd)
            assert rc2 == 1 and "internal error" not in err2, (text, err2)
        return
    rc, out, err = run(capsys, "analyze", path, "--format", "json")
    assert rc in (0, 3), (text, err)
    doc = json.loads(out)
    assert (rc == 0) == doc["feasible"] == doc["verdict"]["ok"]
    assert doc["feasible"] == all(m["feasible"] for a in doc["applications"]
                                  for m in a["modes"])
    for a in doc["applications"]:
        for m in a["modes"]:
            for cpu in m["processors"]:
                if cpu["feasible"]:
                    assert all(p["schedulable"] for p in cpu["processes"]), text
    rc_text, out, err = run(capsys, "analyze", path)
    assert rc_text == rc and out.startswith("Verdict: ")
    rc, out, err = run(capsys, "simulate", path, "--horizon", "200 ms")
    assert rc in (0, 3), (text, out, err)  # 4 would be a cross-check failure: a bug
    rc, _, err = run(capsys, "gen", "dot", path, "-o", tmp_path / "dot")
    assert rc == 0, err
