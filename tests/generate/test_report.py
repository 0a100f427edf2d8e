"""metah report: a self-contained HTML file, checked as text and as a person sees it in
headless Chromium (DOM dump and screenshot)."""

from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

import pytest

from metah_py.generate.report import inline_svg
from tests.generate.helpers import MODELS, ROOT, metah, need

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]


def _chromium(*args: str) -> subprocess.CompletedProcess[str]:
    exe = need("chromium")
    with tempfile.TemporaryDirectory(prefix="metah-chromium-") as profile:
        return subprocess.run([exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args],
                              capture_output=True, text=True, timeout=120, check=False)


@pytest.fixture(scope="module")
def figure8_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    need("dot")
    out = tmp_path_factory.mktemp("report") / "report.html"
    assert metah("report", MODELS / "figure8.mh", "-o", out) == 3  # infeasible, as analyze
    return out


def test_report_is_self_contained(figure8_report: Path) -> None:
    html = figure8_report.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>")
    assert "Processor schedule is infeasible: infeasible under any fixed-priority order "\
           "although utilization is 86.4%; feasible under EDF" in html
    assert html.count("<svg") == 2  # architecture + Gantt
    assert "<script" not in html and "<link" not in html and " src=" not in html
    assert not re.search(r"url\((?!#)", html)  # no external url(...) reference
    assert "<?xml" not in html and "<!DOCTYPE svg" not in html
    ids = re.findall(r'\bid="([^"]+)"', html)
    assert len(ids) == len(set(ids))  # the inline SVGs share one id space


def test_report_multimode_has_a_section_per_mode(tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    assert metah("report", MODELS / "multimode_robot.mh", "-o", out) == 0
    html = out.read_text()
    for mode in ("explore", "track", "return_home"):
        assert f'id="patrol-{mode}"' in html
    assert html.count("<svg") == 6
    assert "queue 1 needed, 4 declared (drop_oldest)" in html
    assert "obstacle_reaction" in html
    assert out.stat().st_mode & 0o044 == 0o044  # readable like any other file
    again = tmp_path / "again.html"
    assert metah("report", MODELS / "multimode_robot.mh", "-o", again) == 0
    assert again.read_bytes() == out.read_bytes()  # deterministic
    assert "<metadata>" not in html


def test_report_in_headless_chromium(figure8_report: Path, tmp_path: Path) -> None:
    dom = _chromium("--dump-dom", figure8_report.as_uri())
    assert dom.returncode == 0, dom.stderr
    text = dom.stdout
    assert "Infeasible: 1 requirement does not hold:" in text
    assert "processor cpu is infeasible: B can miss its deadline 7 ms" in text
    assert "Processor cpu (rate monotonic)" in text
    assert "Total utilization = 86.4%" in text and "Breakdown utilization = 83.4%" in text
    rows = re.findall(r'<tr class="(row-ok|bad)"><td>(\w+)</td>', text)
    assert rows == [("row-ok", "A"), ("bad", "B")]
    assert "B misses its deadline 7 ms by 250 us" in text
    assert "Or schedule the processor with EDF" in text
    assert text.count("<svg") == 2
    shot = tmp_path / "report.png"
    res = _chromium(f"--screenshot={shot}", "--window-size=1280,2000", figure8_report.as_uri())
    assert res.returncode == 0, res.stderr
    data = shot.read_bytes()
    assert data[:4] == b"\x89PNG" and len(data) > 50_000  # a real page, not a blank one


def test_inline_svg_prefixes_ids() -> None:
    svg = ('<?xml version="1.0"?>\n<!DOCTYPE svg PUBLIC "x" "y">\n<!-- c -->\n'
           '<svg><defs><clipPath id="p1"/></defs><g id="a" clip-path="url(#p1)">'
           '<use xlink:href="#m1"/></g></svg>')
    out = str(inline_svg(svg, "k"))
    assert out.startswith("<svg>")
    assert 'id="k-p1"' in out and "url(#k-p1)" in out and 'href="#k-m1"' in out


@pytest.mark.parametrize(("argv", "code", "needle"), [
    (["report", "missing.mh", "-o", "{out}"], 1, "missing.mh: error: cannot read file"),
    (["report", str(ROOT / "tests/cases/syntax_error.mh"), "-o", "{out}"], 1,
     "syntax_error.mh:4:1: error:"),
    (["report", str(MODELS / "figure8.mh"), "-o", "{out}", "--mode", "nope"], 2,
     "no mode nope"),
    (["report", str(MODELS / "figure8.mh"), "-o", "{out}", "--horizon", "soon"], 2,
     "[MH311]"),
    (["report", str(MODELS / "figure8.mh")], 2, "required: -o"),
])
def test_bad_input(argv: list[str], code: int, needle: str, tmp_path: Path,
                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.html"
    assert metah(*[a.replace("{out}", str(out)) for a in argv]) == code
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not out.exists()


def test_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert metah("report", MODELS / "figure8.mh", "-o", blocker / "r.html") == 1
    assert "cannot write into" in capsys.readouterr().err


def test_report_without_graphviz(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    out = tmp_path / "r.html"
    assert metah("report", MODELS / "goto_xy.mh", "-o", out) == 0
    html = out.read_text()
    assert "the architecture diagram is left out" in html
    assert html.count("<svg") == 1  # the Gantt chart needs no Graphviz
    assert "warning: Graphviz 'dot' not found" in capsys.readouterr().err


def _many_mode_model(path: Path, modes: int) -> Path:
    """``modes`` modes over four processes; mode m3 also runs ``heavy`` (infeasible)."""
    procs = [("a", "10 ms", "2 ms"), ("b", "20 ms", "4 ms"), ("c", "40 ms", "8 ms"),
             ("heavy", "10 ms", "7 ms")]
    text = "processor cpu is\n  scheduling => rate_monotonic;\nend cpu;\n\n"
    for name, period, exec_time in procs:
        text += (f"process {name} is\nattributes\n  period => {period};\n"
                 f"  execution_time => {exec_time};\nend {name};\n\n")
    text += "application many is\n  processes a, b, c, heavy;\n  on cpu;\n  modes\n"
    for m in range(modes):
        active = {0: "a", 1: "a, b", 3: "a, b, heavy"}.get(m % 4, "a, b, c")
        initial = "initial " if m == 0 else ""
        text += f"    {initial}mode m{m} is\n      processes {active};\n    end m{m};\n"
    text += "end many;\n"
    path.write_text(text, encoding="utf-8")
    return path


def test_many_mode_report_draws_the_modes_a_reader_opens(tmp_path: Path) -> None:
    """Above COMPACT_MODES sections, pictures only for the initial mode and the
    infeasible ones; every mode keeps its tables and says how it differs."""
    from metah_py.generate.report import COMPACT_MODES

    need("dot")
    n = COMPACT_MODES + 2
    model = _many_mode_model(tmp_path / "many.mh", n)
    out = tmp_path / "many.html"
    assert metah("report", model, "-o", out) == 3  # the heavy modes miss
    html = out.read_text(encoding="utf-8")
    sections = re.findall(r'<section class="mode" id="([^"]+)">(.*?)</section>', html, re.S)
    assert [a for a, _ in sections] == [f"many-m{m}" for m in range(n)]
    drawn = {a for a, body in sections if '<figure class="diagram">' in body
             or "its architecture diagram applies" in body}  # m7 refers to m3's
    infeasible = {f"many-m{m}" for m in range(n) if m % 4 == 3}
    assert drawn == {"many-m0"} | infeasible
    for anchor, body in sections:
        # every mode has its tables, or points to an earlier mode showing the same figures
        same = re.search(r'as in mode <a href="#([^"]+)">([^<]+)</a>: its tables apply', body)
        if same is None:
            assert "<table class=\"processes\">" in body
        else:
            target = html[html.index(f'id="{same.group(1)}"'):]
            assert target.index('<table class="processes">') < target.index("</article>")
            assert same.group(1).startswith(f"many-{same.group(2)}-")
        if anchor in drawn:
            assert '<figure class="gantt">' in body or "simulated schedule applies" in body
            continue
        assert "Not drawn in this many-mode report" in body
        assert f"--mode {anchor.removeprefix('many-')} -o" in body
        assert '<a href="#many-m0">m0</a>' in body
    m1 = dict(sections)["many-m1"]
    assert "active here only: b;" in m1
    m4 = dict(sections)["many-m4"]
    assert "the same processes and nodes." in m4
    # m4 runs m0's processes: its processor shows m0's figures by reference, verdict kept
    assert 'as in mode <a href="#many-m0-cpu">m0</a>: its tables apply' in m4
    assert '<table class="processes">' not in m4 and 'class="verdict ok"' in m4
    # the index of modes and their verdicts comes first
    assert html.index("<nav>") < html.index('<section class="mode"')


def test_few_modes_keep_every_picture(tmp_path: Path) -> None:
    need("dot")
    model = _many_mode_model(tmp_path / "few.mh", 4)
    out = tmp_path / "few.html"
    assert metah("report", model, "-o", out) == 3
    html = out.read_text(encoding="utf-8")
    assert "Not drawn" not in html and html.count('<figure class="diagram">') == 4
    assert "its tables apply" not in html  # a short report repeats every table
