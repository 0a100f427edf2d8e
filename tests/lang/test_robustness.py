"""Whatever the input, ``metah check`` reports located diagnostics and never a traceback."""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.cli import main
from tests.conftest import ROOT

GOTO = (ROOT / "models" / "goto_xy.mh").read_bytes()


def run_check(tmp_path: Path, data: bytes, capsys: pytest.CaptureFixture[str],
              *extra: str) -> tuple[int, str, str]:
    f = tmp_path / "input.mh"
    f.write_bytes(data)
    rc = main(["check", *extra, str(f)])
    out, err = capsys.readouterr()
    return rc, out, err


def _assert_located_failure(rc: int, out: str, err: str, path: Path) -> None:
    assert rc == 1
    assert "Traceback" not in out + err
    first = out.splitlines()[0]
    assert first.startswith(f"{path}:"), first
    assert first.rstrip().endswith("]")
    assert ": error: " in first


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"   \n\n",
        b"\x00\x01\x02\xff\xfe",
        b"process",
        GOTO[: len(GOTO) // 2],
        GOTO[:-5],
        b"\xef\xbb\xbfprocess p is end p;",
        "type Δ;".encode(),
        b"process p is\nattributes\n  period => 10 ms;\n",
        b"(((((((((((((((((((((((((((((((((((((((((((((",
        b"-- only a comment",
    ],
    ids=["empty", "blank", "binary", "keyword", "half", "truncated", "bom", "unicode",
         "unterminated", "parens", "comment"],
)
def test_bad_bytes(tmp_path: Path, capsys: pytest.CaptureFixture[str], data: bytes) -> None:
    rc, out, err = run_check(tmp_path, data, capsys)
    assert "Traceback" not in out + err
    if rc == 0:  # empty or comment-only files are valid (empty) models
        assert data.strip() == b"" or data.startswith(b"--")
    else:
        _assert_located_failure(rc, out, err, tmp_path / "input.mh")


def test_megabyte_of_junk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rng = random.Random(7)
    junk = bytes(rng.randrange(32, 127) for _ in range(1 << 20))
    rc, out, err = run_check(tmp_path, junk, capsys)
    _assert_located_failure(rc, out, err, tmp_path / "input.mh")


def test_non_utf8_position(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run_check(tmp_path, b"type A;\ntype B\xe9;\n", capsys)
    assert rc == 1
    assert out.startswith(f"{tmp_path / 'input.mh'}:2:7: error:")
    assert "[MH102]" in out


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=400) | st.text(alphabet="process isend;:=>()-.0123456789msu\n",
                                        max_size=300).map(str.encode))
def test_fuzz_never_tracebacks(data: bytes) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "x.mh"
        f.write_bytes(data)
        import contextlib
        import io

        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["check", str(f)])
        assert rc in (0, 1)
        assert "Traceback" not in out.getvalue() + err.getvalue()
        assert "internal error" not in err.getvalue()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, len(GOTO)), st.integers(0, 255))
def test_mutated_model_never_tracebacks(pos: int, byte: int) -> None:
    import contextlib
    import io
    import tempfile

    data = GOTO[:pos] + bytes([byte]) + GOTO[pos + 1:]
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "x.mh"
        f.write_bytes(data)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["check", str(f)])
        assert rc in (0, 1)
        assert "internal error" not in err.getvalue()


def test_every_error_in_one_pass(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["check", str(ROOT / "tests" / "cases" / "times.mh"),
               str(ROOT / "tests" / "cases" / "ports.mh")])
    out, _ = capsys.readouterr()
    assert rc == 1
    assert out.count(": error: ") >= 12
    assert "in 2 of 2 files" in out.splitlines()[-1]


def test_clean_model_summary(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["check", str(ROOT / "models" / "goto_xy.mh")])
    out, _ = capsys.readouterr()
    assert rc == 0
    assert out.strip() == "Success: no errors in 1 file (3 processes)"


def test_json_output(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["check", "--format", "json", str(ROOT / "tests" / "cases" / "binding.mh")])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 1
    assert doc["errors"] == len([d for d in doc["files"][0]["diagnostics"]
                                 if d["severity"] == "error"])
    codes = {d["code"] for d in doc["files"][0]["diagnostics"]}
    assert {"MH310", "MH314", "MH405", "MH201"} <= codes
    first = doc["files"][0]["diagnostics"][0]
    assert set(first) == {"path", "line", "col", "severity", "code", "message"}


def test_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check"]) == 2
    assert main(["frobnicate"]) == 2
    assert main([]) == 2
    assert main(["check", "--format", "xml", "a.mh"]) == 2


def test_fmt_check_and_in_place(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "m.mh"
    src.write_bytes(GOTO.replace(b"  period => 500 ms;", b"  period =>   500 ms;"))
    assert main(["fmt", "--check", str(src)]) == 1
    assert "would be reformatted" in capsys.readouterr().out
    assert main(["fmt", "-i", str(src)]) == 0
    assert main(["fmt", "--check", str(src)]) == 0
    assert main(["check", str(src)]) == 0


def test_fmt_refuses_broken_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "m.mh"
    src.write_bytes(b"process p is\nattributes\n  period => 0.5 ns;\nend p;\n")
    before = src.read_bytes()
    assert main(["fmt", "-i", str(src)]) == 1
    assert src.read_bytes() == before
    assert "[MH304]" in capsys.readouterr().err
    assert not [p for p in os.listdir(tmp_path) if p != "m.mh"]


_VALUE = st.text(alphabet="0123456789 .-msun()=>,xy\"", min_size=0, max_size=24)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["period", "deadline", "offset", "execution_time", "nodes",
                        "priority", "criticality", "queue_size"]), _VALUE)
def test_attribute_values_never_crash(attr: str, value: str) -> None:
    """Any text in an attribute position gives diagnostics, never an exception."""
    from metah_py.commands.common import load_checked

    text = (f"type T;\nprocess p is\n  o : out event data T {{ queue_size => {value}; }};\n"
            f"attributes\n  period => 10 ms;\n  {attr} => {value};\nend p;\n")
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "v.mh"
        f.write_text(text, encoding="utf-8")
        loaded = load_checked(str(f))  # must not raise
        assert all(x.span.line >= 1 for x in loaded.diagnostics)


@pytest.mark.parametrize(("text", "col", "message"), [
    ("process p is\nattributes\n  period => 10 ms\n  execution_time => 1 ms;\nend p;\n",
     (4, 3), "expected one of ';', 'step', found 'execution_time'"),
    ("process p is\n  x : inout data T;\nend p;\n", (2, 7),
     "expected 'in' or 'out', found 'inout'"),
    ("proces p is end p;", (1, 1),
     "expected a declaration (type, processor, bus, shared data, process, application), "
     "found 'proces'"),
    ("import lib.mh;\n", (1, 8), "expected a string in double quotes, found 'lib'"),
    ("process p is end p", (1, 19), "expected ';', found the end of the file"),
    ("application a is\n  connections\n    p.o -> q;\nend a;\n", (3, 12),
     "expected a port 'process.port', found 'q'"),
    ("process p is\nattributes\n  period => ;\nend p;", (3, 13), "a value (a time such as"),
])
def test_syntax_errors_speak_the_language(text: str, col: tuple[int, int], message: str) -> None:
    """Syntax errors name what was expected as a user writes it, and what was found;
    never a grammar rule (Atom, Direction, EOF, token)."""
    from metah_py.diagnostics import Diagnostics
    from metah_py.lang import load_text

    d = Diagnostics()
    load_text(text, "<s>", d)
    (diag,) = d.items
    assert (diag.span.line, diag.span.col, diag.code) == (*col, "MH101")
    assert message in diag.message, diag.message
    for jargon in ("Atom", "Direction", "String", "EOF", "token", "RegExMatch"):
        assert jargon not in diag.message


def test_misspellings_get_the_closest_name(tmp_path: Path) -> None:
    from metah_py.commands.common import load_checked

    f = tmp_path / "m.mh"
    f.write_text("type Vector;\nprocessor cpu is\n  scheduling => rate_monotnic;\nend cpu;\n"
                 "process p is\n  out1 : out data Vektor;\nattributes\n  perod => 1 ms;\n"
                 "  period => 10 ms;\n  execution_time => 1 ms;\nend p;\n"
                 "application a is\n  processes p;\n  connections\n    p.out2 -> p.out1;\n"
                 "  on cpus;\nend a;\n", encoding="utf-8")
    got = {(d.span.line, d.code): d.message for d in load_checked(str(f)).diagnostics}
    assert got[(3, "MH205")].endswith("did you mean 'rate_monotonic'?")
    assert "did you mean 'Vector'?" in got[(6, "MH201")]
    assert got[(8, "MH204")].endswith("did you mean 'period'?")
    assert got[(15, "MH201")].endswith("did you mean 'out1'?")
    assert got[(16, "MH201")].endswith("did you mean 'cpu'?")
