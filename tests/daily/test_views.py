"""Readable output for many modes: ``analyze`` / ``simulate`` / ``mlab2mh`` views
(``--quiet``, ``--summary``, the default, ``--verbose``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.analysis.render import render_text
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.cli import main, mlab2mh
from metah_py.commands.summary import MANY_MODES
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from tests.conftest import ROOT
from tests.translate.mlab_paths import require_mlab


def many_modes(n: int, bad: int | None) -> str:
    """A model with ``n`` modes; in mode ``bad`` a heavy process makes cpu infeasible."""
    modes = "".join(
        f"    {'initial ' if i == 0 else ''}mode m{i} is\n"
        f"      processes a{',heavy' if i == bad else ''};\n    end m{i};\n"
        for i in range(n))
    return f"""processor cpu is
  scheduling => rate_monotonic;
end cpu;
process a is
attributes
  period => 10 ms;
  execution_time => 4 ms;
end a;
process heavy is
attributes
  period => 20 ms;
  execution_time => 15 ms;
end heavy;
application app is
  processes a, heavy;
  on cpu;
  modes
{modes}end app;
"""


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    rc = main(list(argv))
    return rc, capsys.readouterr().out


def test_many_modes_default_is_summary_and_what_fails(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    n = MANY_MODES + 4
    path = tmp_path / "m.mh"
    path.write_text(many_modes(n, bad=3), encoding="utf-8")
    rc, default = _run(capsys, "analyze", str(path))
    assert rc == 3
    lines = default.splitlines()
    assert lines[0].startswith("Verdict: INFEASIBLE")
    rows = [ln for ln in lines if ln.startswith("m") and " cpu " in ln]
    assert [r.split()[0] for r in rows] == [f"m{i}" for i in range(n)]
    assert "INFEASIBLE" in next(r for r in rows if r.startswith("m3 "))
    assert all("feasible" in r and "INFEASIBLE" not in r for r in rows if not
               r.startswith("m3 "))
    # the details of the failing mode only
    assert "== app, mode m3" in default
    assert "== app, mode m0" not in default
    assert f"(details of the other {n - 1} modes: --verbose)" in default
    # --verbose is the full report, as the library renders it
    rc, verbose = _run(capsys, "analyze", "--verbose", str(path))
    system = load_file(path, Diagnostics())
    assert system is not None
    full = render_text(analyse_system(system, AnalysisConfig()))
    assert rc == 3 and verbose.startswith(full)
    assert len(verbose.splitlines()) > 3 * len(lines) / 2
    rc, summary = _run(capsys, "analyze", "--summary", str(path))
    assert rc == 3 and "== app" not in summary
    assert len([ln for ln in summary.splitlines() if ln.startswith("m") and " cpu " in ln]) == n
    rc, quiet = _run(capsys, "analyze", "-q", str(path))
    assert rc == 3
    assert quiet.splitlines()[0] == lines[0] and "mode" not in quiet.splitlines()[0]
    assert len(quiet.splitlines()) == 2  # the verdict and its one reason


def test_few_modes_default_is_unchanged(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "m.mh"
    path.write_text(many_modes(MANY_MODES, bad=None), encoding="utf-8")
    rc, default = _run(capsys, "analyze", str(path))
    rc2, verbose = _run(capsys, "analyze", "--verbose", str(path))
    assert rc == rc2 == 0 and default == verbose


def test_simulate_views(capsys: pytest.CaptureFixture[str]) -> None:
    model = str(ROOT / "models" / "multimode_robot.mh")
    modes = ["--mode", "explore", "--mode", "track"]
    rc, summary = _run(capsys, "simulate", "--summary", *modes, model)
    assert rc == 0
    rows = [ln.split() for ln in summary.splitlines() if ln.startswith(("explore", "track"))]
    assert sorted((r[0], r[1]) for r in rows) == [
        ("explore", "nav_cpu"), ("explore", "vision_cpu"), ("track", "nav_cpu"),
        ("track", "vision_cpu")]
    assert all(r[-1] == "OK" for r in rows)
    rc, quiet = _run(capsys, "simulate", "-q", *modes, model)
    jobs = sum(int(r[-3]) for r in rows)
    assert rc == 0 and quiet == (f"2 modes, 4 processor schedules, {jobs} jobs: no deadline "
                                 "missed; cross-check OK\n")


def test_a_many_mode_robot_reads_in_a_screenful(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    lib = ["--library", str(mlab / "library"), "--profile",
           str(ROOT / "models" / "profiles" / "pioneer.toml")]
    # warnings are counted by code in the summary (the bidder's CNP procedures: ML601)
    bidder = mlab / "cdl" / "demos" / "ao-fnc_demos" / "sample-type-I-bidder.cdl"
    assert mlab2mh(["translate", str(bidder), *lib, "-o", str(tmp_path / "b"),
                    "--summary"]) == 0
    out, err = capsys.readouterr()
    (line,) = out.splitlines()
    assert line.endswith(": 5 modes (7 transitions), 4 processes")
    assert "robot sample_type_I_bidder" in line
    assert "[ML601]" not in err and "warnings (ML601 x" in err
    # the corpus's largest product: a 12-state wheels FSA with a 2-state camera FSA
    cdl = (mlab / "cdl" / "demos" / "mars2020_demos" / "tsrb-parking-archives"
           / "tsrb-mission-oa.cdl")
    argv = ["translate", str(cdl), *lib, "-o", str(tmp_path)]
    assert mlab2mh([*argv, "--summary"]) == 0
    out, err = capsys.readouterr()
    (line,) = out.splitlines()
    assert line.endswith(": 24 modes (24 combinations of 2 FSAs, 33 transitions), "
                         "4 processes") and "robot tsrb_mission_oaRobot1" in line
    assert mlab2mh([*argv, "--quiet"]) == 0
    out, err = capsys.readouterr()
    (model,) = out.splitlines()
    assert model.endswith(".mh") and "coverage" not in err and "[ML601]" not in err
    rc, default = _run(capsys, "analyze", "--no-sensitivity", model)
    assert rc == 0 and len(default.splitlines()) < 100
    assert default.count("pioneer_cpu") == 24
    rc, verbose = _run(capsys, "analyze", "--no-sensitivity", "-v", model)
    assert rc == 0 and len(verbose.splitlines()) > 50 * len(default.splitlines())
