"""``metah gen runtime`` (golden, deterministic, ruff + mypy --strict clean, no code from
a model's names, stubs never overwritten) and ``metah run`` (contract forms, JSON,
exit statuses, trace)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest

from metah_py.cli import main
from metah_py.generate.runtime import node_stubs, runtime_package
from metah_py.runtime import RunOptions, run
from metah_py.runtime.generated import import_wiring, load_application
from tests.runtime.helpers import ROOT, spec_of, stolen_ns

MODELS = ROOT / "models"
GOLDEN = ROOT / "tests" / "generate" / "golden" / "runtime"
BIN = Path(sys.executable).parent


def test_golden_goto_xy(update_golden: bool) -> None:
    app = load_application(str(MODELS / "goto_xy.mh"))
    files = dict(runtime_package(app))
    files["nodes.py"] = node_stubs(app)
    for name, text in files.items():
        golden = GOLDEN / "goto_xy" / (name.replace("/", ".") + ".txt")
        text = text.replace(repr(str(MODELS / "goto_xy.mh")), "'models/goto_xy.mh'")
        if update_golden:
            golden.parent.mkdir(parents=True, exist_ok=True)
            golden.write_text(text)
        assert text == golden.read_text(), name


def test_generated_wiring_is_the_model_and_the_analysis() -> None:
    """What metah run executes (the generated code) equals what the analysis built."""
    from metah_py.runtime.generated import load_spec

    for model in ("goto_xy.mh", "multimode_robot.mh", "figure8_edf.mh",
                  "overrun_containment.mh"):
        spec = load_spec(str(MODELS / model))
        assert load_application(str(MODELS / model)) == spec
        assert runtime_package(spec) == runtime_package(spec)  # deterministic


HOSTILE = '''
type None;
processor class is scheduling => rate_monotonic; end class;
process def is
  return : out data None;
attributes
  period => 10 ms;
  nodes => (print => 1 ms { implementation => "os:system"; }, __import__ => 1 ms, lambda => 1 ms);
end def;
process True is
  if : in data None;
attributes
  period => 20 ms; execution_time => 1 ms;
end True;
application match is
  processes def, True;
  connections def.return -> True.if;
  on class;
end match;
'''


@pytest.fixture(scope="module")
def mypy_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One fresh mypy cache for this module's lint runs: the first run analyses the
    standard library stubs and the metah_py modules the generated code imports, the next
    reuses them (a fresh directory, so no stale state from a user's cache)."""
    return tmp_path_factory.mktemp("mypy-cache")


def test_hostile_names_cannot_inject_code(tmp_path: Path, mypy_cache: Path) -> None:
    """Python keywords and builtins as model names, a path with quotes and a newline:
    the generated package compiles, passes ruff and mypy --strict, and round-trips every
    name as data."""
    weird = tmp_path / 'a"b\'c\nd.mh'
    weird.write_text(HOSTILE)
    app = spec_of(HOSTILE)
    app = type(app)(app.name, str(weird), app.processors, app.processes, app.connections,
                    app.modes, app.analysis)
    files = runtime_package(app)
    pkg = "match_"
    assert set(files) == {f"{pkg}/__init__.py", f"{pkg}/__main__.py", f"{pkg}/wiring.py"}
    back = import_wiring(files[f"{pkg}/wiring.py"], pkg)
    assert back == app
    out = tmp_path / "out"
    for name, text in files.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text)
    (out / "nodes.py").write_text(node_stubs(app))
    stubs = (out / "nodes.py").read_text()
    assert "def def_print(ctx: NodeContext)" in stubs and "def True_(ctx" in stubs
    assert "os:system" not in stubs  # an implementation string is data, never code
    _lint(out, [pkg, "nodes.py"], mypy_cache)


def _lint(folder: Path, targets: list[str], cache: Path) -> None:
    ruff = subprocess.run([str(BIN / "ruff"), "check", "--no-cache", *targets], cwd=folder,
                          capture_output=True, text=True)
    assert ruff.returncode == 0, ruff.stdout + ruff.stderr
    mypy = subprocess.run([str(BIN / "mypy"), "--strict", "--cache-dir", str(cache),
                           *targets], cwd=folder,
                          capture_output=True, text=True)
    assert mypy.returncode == 0, mypy.stdout + mypy.stderr


def test_gen_runtime_cli_and_stubs_never_overwritten(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     mypy_cache: Path) -> None:
    out = tmp_path / "gen"
    rc = main(["gen", "runtime", str(MODELS / "goto_xy.mh"), "-o", str(out), "--stubs"])
    assert rc == 0
    assert (out / "goto_xy" / "wiring.py").is_file() and (out / "nodes.py").is_file()
    _lint(out, ["goto_xy", "nodes.py"], mypy_cache)
    (out / "nodes.py").write_text("# mine\n")
    rc = main(["gen", "runtime", str(MODELS / "goto_xy.mh"), "-o", str(out), "--stubs"])
    assert rc == 0 and (out / "nodes.py").read_text() == "# mine\n"
    assert "[MH564]" in capsys.readouterr().err
    # the generated package runs (python -m) with the stubs as implementation
    (out / "nodes.py").unlink()
    main(["gen", "runtime", str(MODELS / "goto_xy.mh"), "-o", str(out), "--stubs"])
    proc = subprocess.run([sys.executable, "-m", "goto_xy", "--duration", "1s", "--clock",
                           "virtual", "--isolation", "none", "--impl", "nodes", "--format",
                           "json"], cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["schema"] == "metah-run/1"


def test_run_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["run", str(MODELS / "goto_xy.mh"), "--synthetic", "--duration", "2s",
               "--clock", "virtual", "--isolation", "none", "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["exit_status"] == 0 and doc["within_analysis"]
    assert doc["schema"] == "metah-run/1" and doc["isolation"] == "none"
    steer = next(p for p in doc["processes"] if p["name"] == "steer")
    assert steer["jobs"] == 20 and steer["misses"] == 0
    for key in ("execution_time_max_ns", "execution_time_p99_ns", "release_lateness_p50_ns",
                "release_lateness_p99_ns", "release_lateness_max_ns", "response_time_max_ns",
                "analysed_response_time_ns", "declared_execution_time_ns"):
        assert isinstance(steer[key], int), key
    assert steer["response_time_max_ns"] <= steer["analysed_response_time_ns"]
    assert all(c["violations"] == 0 for c in doc["connections"])


def test_run_figure8_misses_as_analysed(capsys: pytest.CaptureFixture[str],
                                        tmp_path: Path) -> None:
    """Rate monotonic, fully preemptive (process isolation, the default with two rate
    groups): B misses and A does not, as the paper and the analysis say. (More misses can
    appear on a loaded machine; fewer cannot, since B's worst case is exceeded by the
    schedule itself.)"""
    trace = tmp_path / "run.json"
    rc = main(["run", str(MODELS / "figure8.mh"), "--synthetic", "--duration", "400ms",
               "--format", "json", "--trace", str(trace)])
    doc = json.loads(capsys.readouterr().out)
    assert doc["isolation"] == "process"
    events = json.loads(trace.read_text())["traceEvents"]
    if doc["scheduling"] != "SCHED_FIFO":  # no privilege here: the run is not the proof's
        assert doc["warnings"]
        return
    by = {p["name"]: p for p in doc["processes"]}
    assert rc == 5 and by["B"]["misses"] > 0
    assert any(f["kind"] == "miss" and f["subject"] == "B" for f in doc["findings"])
    assert any(e.get("cat") == "miss" for e in events)
    assert {e["args"]["name"] for e in events if e["name"] == "thread_name"} == {"A", "B"}


def test_run_usage_and_input_errors(capsys: pytest.CaptureFixture[str],
                                    tmp_path: Path) -> None:
    goto = str(MODELS / "goto_xy.mh")
    assert main(["run", goto, "--duration", "-1 s", "--synthetic"]) == 2
    assert main(["run", goto, "--duration", "1s", "--synthetic", "--mode", "nope"]) == 2
    assert "[MH503]" in capsys.readouterr().err
    assert main(["run", goto, "--duration", "1s"]) == 1  # no implementation, no --synthetic
    err = capsys.readouterr().err
    assert "[MH560]" in err and "steer.detect_obstacle has no implementation" in err
    assert main(["run", goto, "--duration", "1s", "--impl", "no_such_module_x"]) == 1
    assert "[MH561]" in capsys.readouterr().err
    # the virtual clock runs process isolation too (fully preemptive), one processor
    assert main(["run", goto, "--duration", "1s", "--synthetic", "--clock", "virtual",
                 "--isolation", "process"]) == 0
    assert "--isolation process (one OS process" not in capsys.readouterr().out
    bad = tmp_path / "bad.mh"
    bad.write_text("process p is attributes period => 1; end p;")
    assert main(["run", str(bad), "--duration", "1s", "--synthetic"]) == 1


def test_analyze_isolation_none_cli(capsys: pytest.CaptureFixture[str]) -> None:
    """metah analyze --isolation none: the limited-preemptive verdict (Figure 8: A, not B,
    can miss: blocked 3.25 ms by B's one node)."""
    rc = main(["analyze", str(MODELS / "figure8.mh"), "--isolation", "none", "--format",
               "json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 3
    cpu = doc["applications"][0]["modes"][0]["processors"][0]
    assert cpu["preemption"] == "nodes" and not cpu["feasible"]
    procs = {p["name"]: p for p in cpu["processes"]}
    assert procs["A"]["blocking_ns"] == 3_250_000 and not procs["A"]["schedulable"]
    assert procs["B"]["schedulable"]
    lim = {p["process"]: p for p in cpu["limited_preemption"]["processes"]}
    assert lim["A"]["blocker"] == "B" and lim["A"]["response_time_ns"] == 5_250_000
    rc = main(["analyze", str(MODELS / "figure8.mh"), "--isolation", "none"])
    out = capsys.readouterr().out
    assert "blocked 3.25 ms by a node of B" in out and "Preemption between nodes only" in out


CPUS3 = """
processor a is end a;
processor b is end b;
processor c is end c;
process p is attributes period => 10 ms; execution_time => 1 ms; end p;
process q is attributes period => 10 ms; execution_time => 1 ms; end q;
process r is attributes period => 10 ms; execution_time => 1 ms; end r;
application x is processes p, q, r; on a (p); on b (q); on c (r); end x;
"""


def test_processors_need_cores(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "three.mh"
    model.write_text(CPUS3)
    n = len(os.sched_getaffinity(0))
    if n < 3:
        assert main(["run", str(model), "--synthetic", "--duration", "50ms"]) == 2
        assert "[MH562]" in capsys.readouterr().err
    rc = main(["run", str(model), "--synthetic", "--duration", "50ms", "--share-cores",
               "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc in (0, 5) and {c["processor"] for c in doc["cores"]} == {"a", "b", "c"}
    assert main(["run", str(model), "--synthetic", "--duration", "50ms", "--isolation",
                 "none"]) == 2
    assert "[MH563]" in capsys.readouterr().err


def test_figure8_edf_meets_every_deadline_with_process_isolation(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """EDF by the ranker (FIFO priorities re-ranked by absolute deadline at every
    release): the Figure 8 pair that misses under RM meets every deadline. A timing
    claim: asserted where SCHED_FIFO is permitted and the machine is not overloaded.

    The pair runs scaled by 10 in time (A = 20 ms every 50 ms, B = 32.5 ms every 70 ms:
    the same utilisation, 86.4 %, and the same RM miss), over 1.4 s (four hyperperiods).
    At the paper's scale the runtime's per-job cost on a loaded VM (up to a few hundred
    microseconds) is several percent of a 5 ms period and took the pair past 100 %, so the
    claim could rarely be asserted; scaled, the same cost is a fraction of a percent."""
    from tests.runtime.helpers import need_realtime

    need_realtime()
    if os.getloadavg()[0] > 2 * (os.cpu_count() or 1):
        pytest.skip("machine overloaded: a timing claim would not be meaningful now")
    text = (MODELS / "figure8_edf.mh").read_text(encoding="utf-8")
    for a, b in (("=> 5 ms;", "=> 50 ms;"), ("=> 7 ms;", "=> 70 ms;"),
                 ("=> 2 ms;", "=> 20 ms;"), ("=> 3.25 ms;", "=> 32.5 ms;")):
        assert a in text
        text = text.replace(a, b)
    model = tmp_path / "figure8_edf_x10.mh"
    model.write_text(text, encoding="utf-8")
    rc = main(["run", str(model), "--synthetic", "--duration", "1400ms", "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["isolation"] == "process" and rc in (0, 5)
    assert {p["period_ns"] for p in doc["processes"]} == {50_000_000, 70_000_000}
    # EDF with implicit deadlines is feasible iff the utilisation is at most 1. The claim
    # holds for the work the machine actually did: each job's measured execution plus the
    # runtime's measured per-job overhead (a 10 % margin for what the per-job figures do
    # not see: ranker wake-ups, context switches). Past that, misses are the right outcome
    # and say nothing about the ranker.
    demand = sum(Fraction(p["execution_time_max_ns"] + p["overhead_p99_ns"], p["period_ns"])
                 for p in doc["processes"])
    if demand > Fraction(9, 10):
        pytest.skip(f"this machine's measured per-job cost makes the pair "
                    f"{float(demand):.0%} utilised: too loaded for the timing claim now")
    # every deadline met by the work the runtime scheduled: the same pair through the API,
    # each job's response without the wall time the machine took while it was pending and
    # no job of the run executed (a VM's steal: see stolen_ns)
    app = spec_of(text)
    res = run(app, options=RunOptions(duration_ns=1_400_000_000, isolation="process",
                                      synthetic="worst"))
    for r in res.records:
        if r.end_ns >= 0:
            deadline = r.release_ns + app.processes[r.process].deadline_ns
            assert r.end_ns - stolen_ns(res.records, r) <= deadline, (
                r, stolen_ns(res.records, r))
