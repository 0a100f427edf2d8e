"""``metah report`` draws a picture once when modes share it (the same active processes
and nodes: the same architecture; the same task sets: the same schedule) and points to
it from the other modes."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from metah_py.cli import main

MODEL = """\
processor cpu is
  scheduling => rate_monotonic;
end cpu;
process a is
attributes
  period => 10 ms;
  nodes => (fast => 1 ms, slow => 3 ms);
end a;
process b is
attributes
  period => 20 ms;
  execution_time => 4 ms;
end b;
application app is
  processes a, b;
  on cpu;
  modes
    initial mode m0 is
      nodes a.fast;
    end m0;
    mode m1 is
      nodes a.fast;
    end m1;
    mode m2 is
      nodes a.slow;
    end m2;
end app;
"""


def test_shared_pictures_are_drawn_once(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "m.mh"
    model.write_text(MODEL, encoding="utf-8")
    out = tmp_path / "r.html"
    assert main(["report", str(model), "-o", str(out)]) == 0
    capsys.readouterr()
    html = out.read_text(encoding="utf-8")
    sections = {name: html[html.index(f'id="app-{name}"'):] for name in ("m0", "m1", "m2")}
    assert html.count('<figure class="gantt">') == 2
    assert '<figure class="gantt">' in sections["m0"].split("</section>")[0]
    m1 = sections["m1"].split("</section>")[0]
    assert '<figure class="gantt">' not in m1
    assert 'mode <a href="#app-m0">m0</a>: its simulated schedule applies' in m1
    if shutil.which("dot"):
        assert html.count('<figure class="diagram">') == 2
        assert 'mode <a href="#app-m0">m0</a>: its architecture diagram applies' in m1
