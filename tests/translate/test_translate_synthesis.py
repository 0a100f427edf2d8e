"""``mlab2mh translate --hardware`` and ``--alternatives`` on a real MissionLab mission:
periods deduced from the robot's hardware through the stopping constraint, and Near's
cheaper substitute Detect as choice points that ``metah synthesize`` decides."""

from __future__ import annotations

import importlib.util
import json
from fractions import Fraction
from pathlib import Path

import pytest

from metah_py.cli import main as metah
from metah_py.cli import mlab2mh
from tests.conftest import ROOT

_spec = importlib.util.spec_from_file_location(
    "mlab_paths", Path(__file__).with_name("mlab_paths.py"))
assert _spec is not None and _spec.loader is not None
mlab_paths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mlab_paths)

HARDWARE = ROOT / "models" / "profiles" / "pioneer_hardware.toml"
PROFILE = ROOT / "models" / "profiles" / "pioneer.toml"
MISSION = "demos/ao-fnc_demos/sample_track/sample_trackRobot1.json"
ALTERNATIVES = """schema = "mlab2mh-alternatives/1"

[alternative.near]
procedure = "IS_AT_GOAL"
keep = ["have_a_goal"]
options = ["near", "detect"]
quality = [10, 6]
"""


def _profile(tmp_path: Path, detect_objects: str | None = None) -> Path:
    """The Pioneer profile without the typed obstacle period (the hardware deduces it)."""
    lines = []
    for line in PROFILE.read_text(encoding="utf-8").splitlines():
        if line.startswith("DETECT_OBSTACLES = \"100 ms\""):
            continue
        if detect_objects and line.startswith("DETECT_OBJECTS = \"1.5 ms\""):
            line = f'DETECT_OBJECTS = "{detect_objects}"'
        lines.append(line)
    path = tmp_path / "profile.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _translate(tmp_path: Path, capsys: pytest.CaptureFixture[str], *extra: str
               ) -> tuple[int, str, str]:
    net = mlab_paths.require_mlab() / "expected" / MISSION
    rc = mlab2mh(["translate", str(net), "-o", str(tmp_path / "out"), *extra])
    out, err = capsys.readouterr()
    return rc, out, err


def test_hardware_deduces_the_obstacle_period(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _translate(tmp_path, capsys, "--profile", str(_profile(tmp_path)),
                              "--hardware", str(HARDWARE))
    assert rc == 0, err
    model = Path(out.strip())
    text = model.read_text(encoding="utf-8")
    # 3 m >= 1.5 m/s * 2p + (1.5 m/s)^2 / (2 * 0.5 m/s^2): p <= 250 ms, the longest choice
    assert "constraint stopping: sonar_range >= max_speed * 2 * rate_250ms.period" in text
    assert "constant max_speed => 1.5 m/s;" in text
    mapping = json.loads(model.with_suffix(".map.json").read_text(encoding="utf-8"))
    assert mapping["processes"]["rate_250ms"]["period"] == "250 ms"
    rc = metah(["analyze", str(model), "--format", "json", "--no-sensitivity"])
    doc = json.loads(capsys.readouterr().out)
    req = doc["requirements"][0]["constraints"][0]
    assert req["name"] == "stopping" and req["holds"] is True
    assert Fraction(req["left"]) == 3 and Fraction(req["right"]) == 3  # tight at 250 ms


def test_hardware_errors_are_located(tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    # a period both deduced and typed
    rc, _, err = _translate(tmp_path, capsys, "--profile", str(PROFILE),
                            "--hardware", str(HARDWARE))
    assert rc == 1 and "[ML333]" in err and "pioneer.toml:" in err
    # too fast for the sonar: no choice meets the constraint
    fast = tmp_path / "fast.toml"
    fast.write_text(HARDWARE.read_text(encoding="utf-8").replace('"1.5 m/s"', '"3 m/s"'),
                    encoding="utf-8")
    rc, _, err = _translate(tmp_path, capsys, "--profile", str(_profile(tmp_path)),
                            "--hardware", str(fast))
    assert rc == 1 and "[ML332]" in err and "fast.toml:15:1" in err
    bad = tmp_path / "bad.toml"
    bad.write_text(HARDWARE.read_text(encoding="utf-8").replace('"3 m"', '"3 meters"'),
                   encoding="utf-8")
    rc, _, err = _translate(tmp_path, capsys, "--profile", str(_profile(tmp_path)),
                            "--hardware", str(bad))
    assert rc == 1 and "[ML331]" in err and "unknown unit 'meters'" in err


def test_alternatives_become_choices_that_synthesis_decides(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    alts = tmp_path / "alts.toml"
    alts.write_text(ALTERNATIVES, encoding="utf-8")
    # object detection at 60 ms per call: not every Near can be kept
    rc, out, err = _translate(tmp_path, capsys, "--profile",
                              str(_profile(tmp_path, "60 ms")), "--hardware", str(HARDWARE),
                              "--alternatives", str(alts))
    assert rc == 0, err
    model = out.strip()
    text = Path(model).read_text(encoding="utf-8")
    assert text.count("  choice near_") == 4  # the mission's four Near(Object) triggers
    rc = metah(["synthesize", model, "--format", "json", "--quiet", "--timeout", "none",
                "--work", "200000000"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["status"] == "optimal"
    chosen = doc["assignment"]["alternatives"]
    assert sorted(chosen.values()) == ["detect", "detect", "near", "near"]
    assert doc["objective"]["terms"][0]["value"] == "32/1"
    assert any(w["status"] == "infeasible" for w in doc["why_not"])
