"""The paper's exploring robot (Figures 9 and 10) as real CDL missions with the shared
library, calibrated on this machine: Near/MoveTo costs more than Detect/GoTo, and on a
processor slow enough to matter it is infeasible and misses deadlines when run, while
Detect/GoTo stays feasible and completes the mission.

Both missions are calibrated in one run (same machine state) and the test derives the
speed factor from the two measured configurations (between their scaling factors), so
the outcome does not depend on how loaded the machine is; the runs use the virtual clock
(declared times), so misses follow from the profile, exactly.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import pytest

from metah_py.cli import main, mlab2mh
from metah_py.diagnostics import Diagnostics
from metah_py.model import ExecTime
from metah_py.translate.profile import dump_profile, load_profile
from tests.robot.conftest import PIONEER
from tests.translate.mlab_paths import ROOT, require_mlab

MISSIONS = ROOT / "models" / "missions"
WORLD = ROOT / "models" / "worlds" / "explore.ovl"
VARIANTS = ("explore_near_moveto", "explore_detect_goto")
VIRTUAL = ["--clock", "virtual", "--isolation", "process"]


def _quiet(argv: list[str], tool: object = main) -> tuple[int, str]:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = tool(argv)  # type: ignore[operator]
    return rc, buf.getvalue()


def _translate(variant: str, profile: Path, out: Path) -> Path:
    lib = require_mlab() / "library"
    rc, _ = _quiet(["translate", str(MISSIONS / f"{variant}.cdl"), "--library", str(lib),
                    "--profile", str(profile), "-o", str(out)], mlab2mh)
    assert rc == 0
    (model,) = sorted(out.glob("*.mh"))
    return model


def _scaling(model: Path) -> Fraction:
    """The smallest scaling factor over the modes (how much slower the processor may be),
    from ``metah analyze --format json``."""
    rc, out = _quiet(["analyze", str(model), "--format", "json"])
    assert rc == 0
    doc = json.loads(out)
    factors = [Fraction(p["scaling_factor_exact"]) for a in doc["applications"]
               for m in a["modes"] for p in m["processors"]]
    assert factors
    return min(factors)


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    lib = require_mlab() / "library"
    out = tmp_path_factory.mktemp("explore") / "explore.toml"
    rc, _ = _quiet(["calibrate", *(str(MISSIONS / f"{v}.cdl") for v in VARIANTS),
                    "--library", str(lib), "--world", str(WORLD), "--profile", str(PIONEER),
                    "--duration", "60s", "--overhead", "100 us", "-o", str(out)])
    assert rc == 0
    return out


def test_both_configurations_complete_the_mission_on_this_machine(
        calibrated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for v in VARIANTS:
        model = _translate(v, calibrated, tmp_path / v)
        assert main(["run", str(model), "--world", str(WORLD), *VIRTUAL, "--until", "final",
                     "--format", "json"]) == 0
        run = json.loads(capsys.readouterr().out)
        (robot,) = run["robots"]
        assert robot["states_visited"] == ["Start", "Explore", "Hide", "Home"], v
        assert robot["collisions"] == 0
        assert math.hypot(robot["pose"]["x"] - 3.0, robot["pose"]["y"] - 3.0) < 0.8


def test_near_moveto_is_infeasible_where_detect_goto_is_feasible(
        calibrated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    near = _translate(VARIANTS[0], calibrated, tmp_path / "n1")
    detect = _translate(VARIANTS[1], calibrated, tmp_path / "d1")
    s_near, s_detect = _scaling(near), _scaling(detect)
    # object sensing (Near, MoveTo) costs more than Detect and dead reckoning (GoTo);
    # both analyses use the same per-procedure budgets (one calibration)
    assert s_near * Fraction(11, 10) < s_detect, (float(s_near), float(s_detect))
    # a processor slower by a factor between the two: Near/MoveTo no longer fits
    factor = math.sqrt(float(s_near) * float(s_detect))
    d = Diagnostics()
    prof = load_profile(calibrated, d)
    assert prof is not None

    def slow(t: ExecTime) -> ExecTime:
        return ExecTime(worst=math.ceil(t.worst * factor / 1000) * 1000)

    slow_prof = replace(prof, exec_procs={k: slow(v) for k, v in prof.exec_procs.items()},
                        fsa_exec=slow(prof.fsa_exec) if prof.fsa_exec else None)
    slow_path = tmp_path / "slow.toml"
    slow_path.write_text(dump_profile(slow_prof, f"speed factor {factor:.2f}"))
    near = _translate(VARIANTS[0], slow_path, tmp_path / "n2")
    detect = _translate(VARIANTS[1], slow_path, tmp_path / "d2")
    capsys.readouterr()
    assert main(["analyze", str(near)]) == 3  # infeasible
    assert main(["analyze", str(detect)]) == 0  # feasible
    capsys.readouterr()
    # its modes are infeasible, so its mode changes are not proven: run it anyway
    assert main(["run", str(near), "--world", str(WORLD), *VIRTUAL, "--until", "final",
                 "--duration", "90s", "--format", "json", "--unproven-changes"]) == 5
    run = json.loads(capsys.readouterr().out)
    assert sum(p["misses"] for p in run["processes"]) > 0
    assert main(["run", str(detect), "--world", str(WORLD), *VIRTUAL, "--until", "final",
                 "--duration", "90s", "--format", "json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert sum(p["misses"] for p in run["processes"]) == 0
    (robot,) = run["robots"]
    assert robot["final_state_reached"] and robot["collisions"] == 0
