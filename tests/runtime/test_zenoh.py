"""Deployment over real Zenoh (``eclipse-zenoh``; no mock): one runtime per processor,
each its own OS process, connected on loopback (``docs/distribution.md``)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import jsonschema
import pytest

from metah_py import schemas
from metah_py.cli import main
from metah_py.commands.run import STARTED
from tests.conftest import ROOT
from tests.runtime.helpers import realtime_permitted

MODEL = ROOT / "models" / "two_processors.mh"
RUN = [sys.executable, "-c",
       "import sys; from metah_py.cli import main; sys.exit(main(sys.argv[1:]))", "run"]


def test_two_processors_for_10_s(capsys: pytest.CaptureFixture[str]) -> None:
    """Zero semantic violations (every value a consumer read is one the analysis allows,
    none stale) and zero misses, with values and events crossing processors."""
    rc = main(["run", str(MODEL), "--zenoh", "--synthetic", "--duration", "10s",
               "--format", "json"])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["schema"] == "metah-run-zenoh/1"
    jsonschema.validate(doc, schemas.load("metah-run-zenoh/1"))
    for p in doc["processors"]:
        jsonschema.validate(p["result"], schemas.load("metah-run/1"))
    by = {p["processor"]: p["result"] for p in doc["processors"]}
    assert set(by) == {"sensing", "control"}
    # zero misses is a timing claim: asserted where SCHED_FIFO is permitted, the machine is
    # not overloaded (as the other runtime timing tests), and the run stayed within what the
    # analysis assumed: every job's measured execution and overhead within the charged
    # budget, every release late by less than the process's analysed slack. A VM that steals
    # time inside a job or wakes a release late breaks the model, not the runtime; then a
    # miss is explained and says nothing. Semantics (violations, stale reads) always.
    timing = realtime_permitted() and os.getloadavg()[0] <= 2 * (os.cpu_count() or 1)
    for name, res in by.items():
        assert res is not None, (name, cap.err)
    within = all(
        p["execution_time_max_ns"] + p["overhead_max_ns"]
        <= p["declared_execution_time_ns"] + p["charged_overhead_ns"]
        and p["analysed_response_time_ns"] is not None
        and p["release_lateness_max_ns"] <= p["deadline_ns"] - p["analysed_response_time_ns"]
        for res in by.values() for p in res["processes"])
    for name, res in by.items():
        if timing and within:
            assert all(p["misses"] == 0 for p in res["processes"]), (name, res["processes"])
        for c in res["connections"]:
            # a value older than LET allows is flagged stale when its producer published
            # late (a timing fault the runtime reports); violations are semantic: never
            assert c["violations"] == 0, (name, c)
            if timing and within:
                assert c["stale"] == 0, (name, c)
    remote = {c["connection"]: c for c in by["control"]["connections"]}
    # LET across processors: pilot (40 ms) reads localizer (20 ms) at exactly 20 ms
    pose = remote["localizer.pose -> pilot.pose"]
    assert pose["min_age_ns"] == pose["max_age_ns"] == 20_000_000  # every read: semantics
    # how many jobs ran to read is a timing figure (a loaded machine skips late jobs):
    # nearly all 250 / 500 where the timing claim holds, some in any case
    full = timing and within
    assert pose["reads"] >= (240 if full else 1), pose
    assert remote["localizer.alarm -> pilot.alarm"]["reads"] >= (490 if full else 1)
    assert "zenoh (control): 0 values sent" in cap.err
    assert rc in (0, 5)  # 5 only for timing figures of a loaded machine, checked above


def test_epoch_agreed_a_processor_that_disappears_is_reported_and_a_restart_rejoins(
        ) -> None:
    """No --epoch: the runtimes agree on one over Zenoh (the leader, the model's first
    processor, proposes it). The producer's runtime is killed 0.5 s into the run: the
    consumer says it disappeared and flags the values it could not get as stale; the
    producer is restarted (still no --epoch): it gets the running epoch from the consumer,
    joins at its next releases, and the consumer says it rejoined."""
    a, b = _free_port(), _free_port()
    common = ["--synthetic", "--no-realtime", "--format", "json"]
    sensing = [*RUN, str(MODEL), "--processor", "sensing", "--duration", "5s",
               "--zenoh-listen", f"tcp/127.0.0.1:{a}", "--zenoh-connect",
               f"tcp/127.0.0.1:{b}", *common]
    first = subprocess.Popen(sensing, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    cons = subprocess.Popen([*RUN, str(MODEL), "--processor", "control", "--duration", "5s",
                             "--zenoh-listen", f"tcp/127.0.0.1:{b}", "--zenoh-connect",
                             f"tcp/127.0.0.1:{a}", *common],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert first.stderr is not None
        epoch = None
        for line in first.stderr:  # the runtime says its epoch when it starts
            if line.startswith(STARTED):
                epoch = int(line.split()[-1])
                break
        assert epoch is not None, "the producer never started"
        time.sleep(max(0.0, (epoch - time.monotonic_ns()) / 1e9 + 0.5))
        first.kill()
        first.wait()
        again = subprocess.run(sensing, capture_output=True, text=True,
                               timeout=60)
        out, err = cons.communicate(timeout=60)
    finally:
        for p in (first, cons):
            if p.poll() is None:
                p.kill()
    assert out, err
    assert again.stdout, again.stderr
    res = json.loads(out)
    assert any("sensing disappeared" in w for w in res["warnings"]), (res["warnings"], err)
    pose = next(c for c in res["connections"] if c["connection"].endswith("pilot.pose"))
    assert pose["stale"] > 0 and pose["violations"] == 0
    assert any(n.startswith("epoch ") and "from robot/epoch/sensing" in n
               for n in res["notices"]), res["notices"]
    rejoin = json.loads(again.stdout)
    # the restart's start-up time is the machine's: if the consumer had ended by then,
    # the restart found no running epoch and started a run of its own (nothing to rejoin)
    if any("proposed here" in n for n in rejoin["notices"]):
        return
    assert any("from robot/epoch/control" in n for n in rejoin["notices"]), rejoin["notices"]
    assert any(n.startswith("joined the run in progress") for n in rejoin["notices"])
    if " 0 values sent" not in again.stderr:  # it released jobs within the run
        assert any("sensing rejoined" in n for n in res["notices"]), res["notices"]
    assert all(c["violations"] == 0 for c in rejoin["connections"])


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port



def test_a_two_robot_mission_runs_one_runtime_per_robot(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The team model of MissionLab's iplan mission (two robots that notify each other,
    docs/mlab2mh.md "Multi-robot missions"): one runtime per robot over Zenoh; every
    message a robot read from the other is one the analysis allows."""
    from metah_py.diagnostics import Diagnostics
    from metah_py.lang.printer import format_system
    from metah_py.model import ExecTime
    from metah_py.translate import cnl
    from metah_py.translate.emit import Options
    from metah_py.translate.network import load_network_json
    from metah_py.translate.pipeline import translate_all
    from metah_py.translate.profile import load_profile
    from metah_py.translate.team import combine
    from tests.translate.mlab_paths import require_mlab

    d = require_mlab()
    diags = Diagnostics()
    prof = load_profile(ROOT / "models" / "profiles" / "pioneer.toml", diags)
    assert prof is not None
    nets = [load_network_json(d / "expected" / "demos" / "mars2020_demos" / "iplan" /
                              f"iplanRobot{k}.json") for k in (1, 2)]
    trs = translate_all(nets, prof, cnl.library_index(d / "library", diags),
                        Options(1_000_000_000, ExecTime(50_000)), diags)
    team = combine(trs, "iplan").system
    # the run starts in the initial mode and stays there (mode changes across processor
    # runtimes are not done): keep that mode only, so each runtime starts quickly
    (app,) = team.applications
    init = app.initial_mode
    assert init is not None
    team = replace(team, applications=(replace(app, modes=(init,)),))
    model = tmp_path / "iplan_team.mh"
    model.write_text(format_system(team))
    rc = main(["run", str(model), "--zenoh", "--synthetic", "--duration", "1s",
               "--format", "json"])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    by = {p["processor"]: p["result"] for p in doc["processors"]}
    assert set(by) == {"iplanRobot1_cpu", "iplanRobot2_cpu"}
    for name, res in by.items():
        assert res is not None, (name, cap.err)
        radio = [c for c in res["connections"] if ".rx_" in c["connection"]]
        assert len(radio) == 2, res["connections"]  # two message paths into each robot
        for c in radio:
            # LET over the radio: read at the analysed age, the same for every read
            assert c["reads"] >= 1 and c["violations"] == 0, c
            if c["reads"] > c["stale"]:
                assert c["min_age_ns"] == c["max_age_ns"] == 200_000_000, c
    assert rc in (0, 5)  # 5: timing figures of a loaded machine (not the claim here)
