"""Everyday command-line items: ``-`` for standard input, ``--traceback``, progress on
stderr, shell completion and ``metah watch``."""

from __future__ import annotations

import io
import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

import metah_py.commands.check as check_command
from metah_py.cli import main
from metah_py.progress import Progress
from tests.conftest import ROOT

FIGURE8 = ROOT / "models" / "figure8.mh"
MULTIMODE = ROOT / "models" / "multimode_robot.mh"
ENTRY = "import sys; from metah_py.cli import main; sys.exit(main(sys.argv[1:]))"
WAIT_S = 120.0  # only to stop a hung child; no outcome depends on speed


def metah(*argv: str, stdin: bytes = b"", cwd: Path | None = None,
          env: dict[str, str] | None = None) -> subprocess.CompletedProcess[bytes]:
    full_env = dict(os.environ, PYTHONPATH=str(ROOT), **(env or {}))
    return subprocess.run([sys.executable, "-c", ENTRY, *argv], input=stdin,
                          capture_output=True, cwd=cwd, env=full_env, timeout=WAIT_S,
                          check=False)


def _stdin(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
           data: bytes, *argv: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    rc = main(list(argv))
    got = capsys.readouterr()
    return rc, got.out, got.err


def test_dash_reads_standard_input(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    text = FIGURE8.read_bytes()
    r = metah("check", "-", stdin=text)  # a real pipe once
    assert r.returncode == 0 and b"Success: no errors in 1 file (2 processes)" in r.stdout
    rc, out, _ = _stdin(monkeypatch, capsys, text, "analyze", "--quiet", "-")
    assert rc == 3 and out.startswith("Verdict: INFEASIBLE")
    bad = text.replace(b"end cpu;", b"end cpu")
    rc, out, err = _stdin(monkeypatch, capsys, bad, "analyze", "-")
    assert rc == 1 and err.startswith("<stdin>:8:1: error: syntax error") and out == ""
    rc, out, _ = _stdin(monkeypatch, capsys, b"\xff\xfe", "check", "-")
    assert rc == 1 and "<stdin>:1:1: error:" in out and "[MH102]" in out
    # fmt: the canonical text on stdout, --check compares with the input, -i refuses
    rc, canonical, _ = _stdin(monkeypatch, capsys, text, "fmt", "-")
    assert main(["fmt", str(FIGURE8)]) == 0
    assert rc == 0 and canonical == capsys.readouterr().out
    assert _stdin(monkeypatch, capsys, canonical.encode(), "fmt", "--check", "-")[0] == 0
    messy = text.replace(b"period => 5 ms;", b"period   =>  5 ms;")
    assert _stdin(monkeypatch, capsys, messy, "fmt", "--check", "-")[0] == 1
    rc, _, err = _stdin(monkeypatch, capsys, text, "fmt", "-i", "-")
    assert rc == 2 and "standard input" in err
    # imports resolve against the working directory
    (tmp_path / "types.mh").write_text("type T;\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    rc, _, err = _stdin(monkeypatch, capsys,
                        b'import "types.mh";\nprocess p is\n  o : out data T;\n'
                        b"attributes\n  period => 1 ms;\n  execution_time => 1 us;\nend p;\n",
                        "check", "-")
    assert rc == 0, err


def test_traceback_on_internal_error(monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    def broken(args: object) -> int:
        raise ZeroDivisionError("deliberate")

    monkeypatch.setattr(check_command, "run", broken)
    monkeypatch.delenv("METAH_TRACEBACK", raising=False)
    assert main(["check", str(FIGURE8)]) == 70
    err = capsys.readouterr().err
    assert "internal error: ZeroDivisionError: deliberate" in err
    assert "Traceback" not in err and "--traceback" in err
    for argv in (["--traceback", "check", str(FIGURE8)], ["check", str(FIGURE8), "--traceback"]):
        assert main(argv) == 70
        err = capsys.readouterr().err
        assert "Traceback (most recent call last)" in err and "in broken" in err
        assert "internal error: ZeroDivisionError: deliberate" in err
    monkeypatch.setenv("METAH_TRACEBACK", "1")
    assert main(["check", str(FIGURE8)]) == 70
    assert "Traceback" in capsys.readouterr().err


def test_version_fast_path(capsys: pytest.CaptureFixture[str]) -> None:
    from metah_py import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"metah-py {__version__}\n"


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_only_on_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("METAH_PROGRESS", raising=False)
    pipe = io.StringIO()
    with Progress("work", 3, stream=pipe, delay=0.0, interval=0.0) as p:
        for _ in range(3):
            p.advance()
    assert pipe.getvalue() == ""
    tty = _Tty()
    with Progress("work", 3, stream=tty, delay=0.0, interval=0.0) as p:
        for i in range(3):
            p.advance(1, f"item{i}")
    shown = tty.getvalue()
    assert "\rwork: 1/3 item0" in shown and "\rwork: 3/3 item2" in shown
    assert shown.endswith("\r")  # erased at the end
    monkeypatch.setenv("METAH_PROGRESS", "never")
    tty = _Tty()
    with Progress("work", 3, stream=tty, delay=0.0) as p:
        p.advance(3)
    assert tty.getvalue() == ""


def test_calibration_progress_is_the_one_helper(monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    # metah calibrate counts simulated seconds through metah_py.progress (it had its own
    # bar: no delay, no METAH_PROGRESS)
    from metah_py.commands.calibrate import _Bar

    monkeypatch.setenv("METAH_PROGRESS", "always")
    bar = _Bar("robot.mh")
    bar(3 * 10**9, 10 * 10**9)
    bar(10 * 10**9, 10 * 10**9)
    bar.done()
    err = capsys.readouterr().err
    assert "\rcalibrating robot.mh (simulated s): 3/10" in err
    assert "\rcalibrating robot.mh (simulated s): 10/10" in err and err.endswith("\r")
    monkeypatch.setenv("METAH_PROGRESS", "never")
    bar = _Bar("robot.mh")
    bar(3 * 10**9, 10 * 10**9)
    bar.done()
    assert capsys.readouterr().err == ""


def test_analyze_progress_does_not_change_the_result(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("METAH_PROGRESS", raising=False)
    rc = main(["analyze", str(MULTIMODE)])
    plain = capsys.readouterr()
    monkeypatch.setenv("METAH_PROGRESS", "always")
    assert main(["analyze", str(MULTIMODE)]) == rc
    shown = capsys.readouterr()
    assert shown.out == plain.out
    assert "analysing: 3/3" in shown.err and "analysing" not in plain.err
    assert main(["analyze", "--format", "json", str(MULTIMODE)]) == rc
    monkeypatch.setenv("METAH_PROGRESS", "never")
    j1 = capsys.readouterr().out
    assert main(["analyze", "--format", "json", str(MULTIMODE)]) == rc
    assert capsys.readouterr().out == j1


def _many_processes(n: int) -> str:
    procs = "".join(f"process p{i} is\nattributes\n  period => {10 + i} ms;\n"
                    f"  execution_time => 50 us;\nend p{i};\n" for i in range(n))
    names = ", ".join(f"p{i}" for i in range(n))
    return (f"processor cpu is\n  scheduling => rate_monotonic;\nend cpu;\n{procs}"
            f"application big is\n  processes {names};\n  on cpu;\nend big;\n")


def test_sensitivity_of_a_big_processor_shows_progress(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    # one mode, 120 processes: the line counts the processes whose sensitivity is settled
    model = tmp_path / "big.mh"
    model.write_text(_many_processes(120), encoding="utf-8")
    monkeypatch.setenv("METAH_PROGRESS", "never")
    rc = main(["analyze", str(model)])
    plain = capsys.readouterr()
    monkeypatch.setenv("METAH_PROGRESS", "always")
    import metah_py.progress as progress_module

    def every_update(label: str, total: int | None = None, **_: object) -> Progress:
        return Progress(label, total, delay=0.0, interval=0.0)  # no wall-clock throttle

    monkeypatch.setattr(progress_module, "progress", every_update)
    assert main(["analyze", str(model)]) == rc
    shown = capsys.readouterr()
    assert shown.out == plain.out and plain.err == ""
    for done in (0, 60, 119):
        assert f"\ranalysing: 0/1 big/default cpu: sensitivity {done}/120" in shown.err
    assert "\ranalysing: 1/1" in shown.err


def test_progress_hooks_never_change_the_analysis() -> None:
    from metah_py.analysis.system import AnalysisConfig, analyse_system
    from metah_py.diagnostics import Diagnostics
    from metah_py.lang import load_file

    system = load_file(MULTIMODE, Diagnostics())
    assert system is not None
    seen: list[tuple[str, ...]] = []
    hooked = AnalysisConfig(on_mode=lambda m: seen.append((m,)),
                            on_sensitivity=lambda c, d, t: seen.append((c, str(d), str(t))))
    assert analyse_system(system, hooked) == analyse_system(system, AnalysisConfig())
    modes = [s[0] for s in seen if len(s) == 1]
    assert modes == [f"patrol/{m.name}" for m in system.applications[0].modes]
    # every processor of every mode counts its processes up from 0
    assert any(s[1:] == ("0", s[2]) for s in seen if len(s) == 3)


def test_simulate_progress_per_mode_does_not_change_the_result(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("METAH_PROGRESS", "never")
    rc = main(["simulate", str(MULTIMODE), "--format", "json"])
    plain = capsys.readouterr()
    monkeypatch.setenv("METAH_PROGRESS", "always")
    assert main(["simulate", str(MULTIMODE), "--format", "json"]) == rc
    shown = capsys.readouterr()
    assert shown.out == plain.out
    assert "simulating: 1/1 mode explore" in shown.err and "simulating" not in plain.err


@pytest.fixture(scope="module")
def bash_script() -> str:
    out = io.StringIO()
    old, sys.stdout = sys.stdout, out
    try:
        assert main(["completion", "bash"]) == 0
    finally:
        sys.stdout = old
    return out.getvalue()


def _complete(tmp_path: Path, script: str, words: list[str]) -> list[str]:
    wrapper = tmp_path / "metah"
    wrapper.write_text(f"#!/bin/sh\nexec {sys.executable} -c '{ENTRY}' \"$@\"\n",
                       encoding="utf-8")
    wrapper.chmod(0o755)
    (tmp_path / "complete.sh").write_text(script, encoding="utf-8")
    quoted = " ".join(f"'{w}'" for w in words)
    probe = (f"source {tmp_path / 'complete.sh'}\nCOMP_WORDS=({quoted})\n"
             f"COMP_CWORD={len(words) - 1}\n_metah\nprintf '%s\\n' \"${{COMPREPLY[@]}}\"\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT), PATH=f"{tmp_path}:{os.environ['PATH']}")
    r = subprocess.run(["bash", "-c", probe], capture_output=True, text=True, cwd=tmp_path,
                       env=env, timeout=WAIT_S, check=False)
    assert r.returncode == 0, r.stderr
    return [w for w in r.stdout.splitlines() if w]


def test_bash_completion(tmp_path: Path, bash_script: str) -> None:
    def complete(*words: str) -> set[str]:
        return set(_complete(tmp_path, bash_script, list(words)))

    assert {"analyze", "check", "watch", "lsp"} <= complete("metah", "")
    assert complete("metah", "ana") == {"analyze"}
    assert complete("metah", "analyze", "--su") == {"--summary"}
    assert complete("metah", "analyze", "--s") == {"--summary", "--sensitivity"}
    assert complete("metah", "analyze", "--format", "") == {"text", "json"}
    assert complete("metah", "gen", "") >= {"dot", "runtime"}
    me = str(tmp_path / "metah")
    modes = complete(me, "analyze", str(MULTIMODE), "--mode", "")
    assert modes == {"explore", "track", "return_home"}


def test_zsh_completion_script(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["completion", "zsh"]) == 0
    out = capsys.readouterr().out
    assert "bashcompinit" in out and "_metah()" in out
    assert main(["completion"]) == 2
    assert main(["completion", "--names", "mode", str(MULTIMODE)]) == 0
    assert capsys.readouterr().out.split() == ["explore", "return_home", "track"]


class _Lines:
    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.q: queue.Queue[str] = queue.Queue()
        assert proc.stdout is not None
        out = proc.stdout
        threading.Thread(target=lambda: [self.q.put(ln) for ln in out], daemon=True).start()

    def until(self, needle: str) -> list[str]:
        seen = []
        while True:
            line = self.q.get(timeout=WAIT_S)
            seen.append(line)
            if needle in line:
                return seen


def test_watch_rechecks_on_save(tmp_path: Path) -> None:
    model = tmp_path / "m.mh"
    text = FIGURE8.read_text(encoding="utf-8")
    model.write_text(text, encoding="utf-8")
    proc = subprocess.Popen(
        [sys.executable, "-c", ENTRY, "watch", "--interval", "0.05", str(model)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT)))
    try:
        lines = _Lines(proc)
        first = lines.until("-- watching")
        assert any(ln.startswith("Verdict: INFEASIBLE") for ln in first)
        model.write_text(text.replace("end cpu;", "end cpu"), encoding="utf-8")
        second = lines.until("-- watching")
        assert any("error: syntax error" in ln and "[MH101]" in ln for ln in second)
        assert any("1 error: not analysed" in ln for ln in second)
        model.write_text(text.replace("execution_time => 3.25 ms;",
                                      "execution_time => 2 ms;"), encoding="utf-8")
        third = lines.until("-- watching")
        assert any(ln.startswith("Verdict: feasible") for ln in third)
        model.write_text(text.replace("execution_time => 3.25 ms;",
                                      "execution_time  =>  2 ms; -- faster"),
                         encoding="utf-8")
        assert "only comments or spacing changed" in lines.until("saved")[-1]
    finally:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=WAIT_S)
        if proc.stdout is not None:
            proc.stdout.close()
    assert rc == 0
