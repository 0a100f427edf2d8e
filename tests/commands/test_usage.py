"""Command-line usage that must be refused or honoured exactly: ``default`` only for
models without modes, repeated ``--mode``, outputs that would overwrite each other or
the input, and messages without leaked placeholders."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main
from tests.conftest import ROOT

MODELS = ROOT / "models"
MULTI = str(MODELS / "multimode_robot.mh")


def run(capsys: pytest.CaptureFixture[str], *args: str | Path) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("argv", [
    ["analyze", MULTI, "--mode", "default"],
    ["analyze", MULTI, "--mode", "default", "--format", "json"],
    ["simulate", MULTI, "--mode", "default"],
    ["gen", "dot", MULTI, "--mode", "default", "-o", "OUT"],
    ["report", MULTI, "--mode", "default", "-o", "OUT/r.html"],
])
def test_default_is_not_a_mode_of_a_model_with_modes(
        argv: list[str], capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_dir = tmp_path / "out"
    argv = [a.replace("OUT", str(out_dir)) for a in argv]
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert "[MH503]" in err and "no mode default" in err
    assert "(modes: explore, return_home, track)" in err  # never offers 'default'
    assert out == "" and not out_dir.exists()


def test_default_is_the_mode_of_a_model_without_modes(
        capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "analyze", MODELS / "goto_xy.mh", "--mode", "default",
                     "--format", "json")
    assert rc == 0 and [m["name"] for m in json.loads(out)["applications"][0]["modes"]] == [
        "default"]
    rc, _, err = run(capsys, "analyze", MODELS / "goto_xy.mh", "--mode", "explore")
    assert rc == 2 and "(modes: default)" in err


def test_simulate_runs_every_mode_given(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "simulate", MULTI, "--mode", "track", "--mode", "explore",
                     "--mode", "track", "--format", "json")
    assert rc == 0
    assert [a["mode"] for a in json.loads(out)["applications"]] == ["track", "explore"]


def test_simulate_outputs_must_differ(capsys: pytest.CaptureFixture[str],
                                      tmp_path: Path) -> None:
    same = tmp_path / "f"
    rc, _, err = run(capsys, "simulate", MODELS / "figure8.mh", "--gantt", same,
                     "--trace", same)
    assert rc == 2 and "[MH501]" in err and not same.exists()
    model = tmp_path / "m.mh"
    model.write_bytes((MODELS / "figure8.mh").read_bytes())
    rc, _, err = run(capsys, "simulate", model, "--gantt", model)
    assert rc == 2 and "is also the input" in err
    assert model.read_bytes() == (MODELS / "figure8.mh").read_bytes()
    rc, _, err = run(capsys, "report", model, "-o", model)
    assert rc == 2 and model.read_bytes() == (MODELS / "figure8.mh").read_bytes()
    rc, _, err = run(capsys, "synthesize", model, "-o", model)  # would lose the choices
    assert rc == 2 and model.read_bytes() == (MODELS / "figure8.mh").read_bytes()


def test_gen_dot_says_what_is_missing(capsys: pytest.CaptureFixture[str],
                                      tmp_path: Path) -> None:
    rc, _, err = run(capsys, "gen", "dot", "-o", tmp_path / "x")
    assert rc == 2
    assert "{codes" not in err and "[MH501]" in err and "not both" not in err
    rc, _, err = run(capsys, "gen", "dot", MULTI, "--network", "n.json", "-o", tmp_path / "x")
    assert rc == 2 and "not both" in err and "{codes" not in err


def test_mh308_formats_times(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    model = tmp_path / "m.mh"
    model.write_text("processor cpu is\nend cpu;\nprocess p is\nattributes\n"
                     "  period => 10 ms;\n  deadline => 2500 us;\n"
                     "  execution_time => 3 ms;\nend p;\n"
                     "application a is\n  processes p;\n  on cpu;\nend a;\n",
                     encoding="utf-8")
    rc, out, err = run(capsys, "check", model)
    assert rc == 0 and "[MH308]" in out + err
    assert "(3 ms) exceeds its deadline (2.5 ms)" in out + err
    assert "(1 process)" in out


@pytest.mark.parametrize("text", ["-- only a comment\n",
                                  "process p is\nattributes\n  period => 10;\nend p;\n"])
def test_textx_generate_reports_bad_models_without_a_traceback(text: str,
                                                               tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    textx = Path(sys.executable).with_name("textx")
    if not textx.exists():
        pytest.skip("textx console script not installed")
    model = tmp_path / "m.mh"
    model.write_text(text, encoding="utf-8")
    proc = subprocess.run([str(textx), "generate", str(model), "--target", "dot", "-o",
                           str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=120, check=False, env={**os.environ})
    said = proc.stdout + proc.stderr
    assert proc.returncode == 1, said
    assert "Traceback" not in said and not (tmp_path / "out").exists()


def test_gen_dot_network_options_with_a_model_are_refused(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = run(capsys, "gen", "dot", MODELS / "figure8.mh", "--default-period", "1 s",
                     "-o", tmp_path / "x")
    assert rc == 2 and "--default-period applies to --network NET only" in err
    assert not (tmp_path / "x").exists()


def test_every_json_output_names_its_schema(capsys: pytest.CaptureFixture[str]) -> None:
    from metah_py.cli import mlab2mh

    for argv, schema in ((["check", MODELS / "figure8.mh", "--format", "json"], "metah-check/1"),
                         (["analyze", MODELS / "figure8.mh", "--format", "json"],
                          "metah-analyze/1"),
                         (["simulate", MODELS / "figure8.mh", "--format", "json"],
                          "metah-simulate/1")):
        _, out, _ = run(capsys, *argv)
        assert json.loads(out)["schema"] == schema
    cnl = ROOT / "tests" / "translate" / "data" / "goto_xy.cnl"
    mlab2mh(["network", str(cnl)])
    assert json.loads(capsys.readouterr().out)["schema"] == "mlab2mh-network/1"
