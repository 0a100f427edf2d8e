"""Every ``--format json`` output validates against the JSON Schema its ``schema`` key
names (``metah_py/schemas``, shipped in the wheel)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from metah_py import schemas
from metah_py.cli import main, mlab2mh
from tests.conftest import ROOT
from tests.translate.mlab_paths import require_mlab

MODELS = ROOT / "models"


def _json(capsys: pytest.CaptureFixture[str], tool: Any, argv: list[str]) -> dict[str, Any]:
    tool(argv)
    doc: dict[str, Any] = json.loads(capsys.readouterr().out)
    return doc


def _valid(doc: dict[str, Any], name: str) -> None:
    assert doc["schema"] == name
    schema = schemas.load(doc["schema"])
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(doc)


def test_every_schema_is_a_valid_schema_with_its_id() -> None:
    for name in schemas.NAMES:
        schema = schemas.load(name)
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["properties"]["schema"] == {"const": name}
    shipped = {p.name for p in Path(schemas.__file__).parent.glob("*.schema.json")}
    assert shipped == {schemas.file_name(n) for n in schemas.NAMES}


@pytest.mark.parametrize("model", ["figure8.mh", "figure8_edf.mh", "multimode_robot.mh",
                                   "goto_xy.mh", "explore_near_moveto.mh",
                                   "overrun_containment.mh"])
def test_analyze_json(model: str, capsys: pytest.CaptureFixture[str]) -> None:
    _valid(_json(capsys, main, ["analyze", "--format", "json", str(MODELS / model)]),
           "metah-analyze/1")


def test_analyze_json_limited_preemption(capsys: pytest.CaptureFixture[str]) -> None:
    _valid(_json(capsys, main, ["analyze", "--format", "json", "--isolation", "none",
                                str(MODELS / "multimode_robot.mh")]), "metah-analyze/1")


def test_a_wrong_document_is_rejected(capsys: pytest.CaptureFixture[str]) -> None:
    doc = _json(capsys, main, ["analyze", "--format", "json", str(MODELS / "figure8.mh")])
    proc = doc["applications"][0]["modes"][0]["processors"][0]["processes"][0]
    proc["response_time_ns"] = 1.5  # times are integers in ns
    with pytest.raises(jsonschema.ValidationError):
        _valid(doc, "metah-analyze/1")


@pytest.mark.parametrize("argv", [["--mode", "explore", "--mode", "track"], []])
def test_simulate_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    _valid(_json(capsys, main, ["simulate", "--format", "json", *argv,
                                str(MODELS / "multimode_robot.mh")]), "metah-simulate/1")


def test_synthesize_json(capsys: pytest.CaptureFixture[str]) -> None:
    _valid(_json(capsys, main, ["synthesize", "--format", "json", "--timeout", "none",
                                str(MODELS / "explore.mh")]), "metah-synthesize/1")


def test_run_json(capsys: pytest.CaptureFixture[str]) -> None:
    # what the run measured does not matter here, only the document's shape
    _valid(_json(capsys, main, ["run", "--synthetic", "--duration", "200ms", "--format",
                                "json", str(MODELS / "goto_xy.mh")]), "metah-run/1")


def test_mlab2mh_network_json(capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    cdl = mlab / "cdl" / "demos" / "ao-fnc_demos" / "sample-type-I-intercept.cdl"
    _valid(_json(capsys, mlab2mh, ["network", str(cdl), "--library", str(mlab / "library")]),
           "mlab2mh-network/1")


def test_check_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.mh"
    bad.write_text("process p is\nattributes\n  period => 10 qs;\nend p;\n", encoding="utf-8")
    capsys.readouterr()
    main(["check", str(MODELS / "figure8.mh"), str(bad), "--format", "json"])
    doc: dict[str, Any] = json.loads(capsys.readouterr().out)
    assert doc["errors"] >= 1  # a document with diagnostics, not only an empty one
    _valid(doc, "metah-check/1")


def test_allocate_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from tests.analysis.test_allocate import MODEL

    src = tmp_path / "m.mh"
    src.write_text(MODEL, encoding="utf-8")
    _valid(_json(capsys, main, ["allocate", str(src), "-o", str(tmp_path / "out.mh"),
                                "--format", "json"]), "metah-allocate/1")


def test_mlab2mh_coverage_json(capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    cdl = mlab / "cdl" / "demos" / "ao-fnc_demos" / "sample-type-I-intercept.cdl"
    _valid(_json(capsys, mlab2mh, ["coverage", str(cdl), "--library", str(mlab / "library"),
                                   "--format", "json"]), "mlab2mh-coverage/1")

