"""``mode a -> b when P.PORT;``: lowering, printing back, and what validation accepts."""

from __future__ import annotations

import re
from pathlib import Path

from metah_py.model import ModeTransition
from metah_py.validate.load import load_checked
from tests.lang.test_fmt import fmt

SRC = """\
type T;
processor cpu is
  scheduling => rate_monotonic;
end cpu;
process a is
  go : out data T;
  ev : out event data T;
attributes
  period => 10 ms;
  nodes => (see => 1 ms, act => 1 ms);
end a;
process b is
attributes
  period => 20 ms;
  execution_time => 5 ms;
end b;
application app is
  processes a, b;
  on cpu;
  modes
    initial mode m1 is
      processes a;
    end m1;
    mode m1 -> m2 when a.go;  -- data out port
    mode m2 is
      processes a, b;
      nodes a.see;
    end m2;
    mode m2->m1 when a.see;   -- a node
    mode m1 -> m2 when a.ev;  -- event data out port
end app;
"""


def _load(text: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    path = tmp_path / "m.mh"
    path.write_text(text, encoding="utf-8")
    return load_checked(str(path))


def test_lowered_and_located(tmp_path: Path) -> None:
    res = _load(SRC, tmp_path)
    assert not [d for d in res.diagnostics if d.severity.value == "error"], res.diagnostics
    app = res.system.applications[0]
    assert [(t.src, t.dst, t.process, t.port) for t in app.transitions] == [
        ("m1", "m2", "a", "go"), ("m2", "m1", "a", "see"), ("m1", "m2", "a", "ev")]
    t = app.transitions[1]
    assert isinstance(t, ModeTransition) and t.label == "m2 -> m1 when a.see"
    assert (t.span.line, t.span.col) == (29, 5)
    assert (t.ref_spans["src"].col, t.ref_spans["dst"].col) == (10, 14)
    assert t.ref_spans["event"].col == 22


def test_fmt_round_trip_keeps_order_and_comments(tmp_path: Path) -> None:
    res = _load(SRC, tmp_path)
    out = fmt(SRC, str(tmp_path / "m.mh"))
    assert re.search(r"\n    mode m1 -> m2 when a\.go; +-- data out port\n", out), out
    assert re.search(r"\n    mode m2 -> m1 when a\.see; +-- a node\n", out), out
    assert out.index("mode m1 -> m2 when a.go") < out.index("mode m2 is")
    again = _load(out, tmp_path)
    assert again.system.applications[0].transitions == \
        res.system.applications[0].transitions
    assert fmt(out, str(tmp_path / "m.mh")) == out


def test_when_is_reserved(tmp_path: Path) -> None:
    res = _load(SRC.replace("process b is", "process when is").replace("end b;", "end when;")
                .replace("processes a, b;", "processes a, when;"), tmp_path)
    assert any(d.code == "MH207" for d in res.diagnostics)
