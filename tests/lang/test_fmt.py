"""``metah fmt`` is lossless: comments (in order) and the model survive, and it is idempotent.

The property test prints a random model, sprinkles comments at random token boundaries
(every legal position: inside attribute and node lists, port and connection property
blocks, modes, flows, after ``end x;``, between a number and its unit ...), with random
blank lines, and formats the result.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text, load_with_layout
from metah_py.lang.printer import format_system
from metah_py.lang.source import COMMENT_OR_STRING
from metah_py.model import System
from tests.conftest import ROOT
from tests.lang.strategies import systems
from tests.lang.test_synth_syntax import MODEL as SYNTH_MODEL

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "60"))
MODELS = sorted((ROOT / "models").glob("**/*.mh"))


def fmt(text: str, path: str = "<fmt>") -> str:
    diags = Diagnostics()
    loaded = load_with_layout(path, diags, text=text)
    assert loaded is not None and not diags.has_errors, (text, diags.items)
    system, layout = loaded
    return format_system(system, only_path=path, layout=layout)


def comments(text: str) -> list[str]:
    return [m.group(0).rstrip() for m in COMMENT_OR_STRING.finditer(text) if not m.group(1)]


def model(text: str, path: str = "<fmt>") -> System:
    diags = Diagnostics()
    base = Path(path).parent if not path.startswith("<") else None
    system = load_text(text, path, diags, base=base)
    assert system is not None and not diags.has_errors, (text, diags.items)
    return system


# Token boundaries of printed text: at whitespace and around punctuation.
_BOUNDARY = re.compile(r"(?<=\s)|(?=\s)|(?<=[;,(){}])|(?=[;,(){}])")
_COMMENT_TEXT = st.text(st.characters(blacklist_categories=("Cc", "Cs"),
                                      blacklist_characters="\n\r\x0b\x0c\x1c\x1d\x1e\x85"
                                      "\u2028\u2029"),
                        max_size=12)


def sprinkle(draw: st.DrawFn, text: str) -> str:
    """``text`` with comments (and blank lines) at random token boundaries."""
    inside = [(m.start(), m.end()) for m in COMMENT_OR_STRING.finditer(text)]
    points = sorted({m.start() for m in _BOUNDARY.finditer(text)
                     if not any(a < m.start() <= b for a, b in inside)})
    if not points:
        return text
    chosen = sorted(draw(st.lists(st.sampled_from(points), max_size=25)))
    out, last = [], 0
    for k, at in enumerate(chosen):
        out.append(text[last:at])
        style = draw(st.sampled_from(["trailing", "own", "blank", "blank_after"]))
        body = f"-- c{k}{draw(_COMMENT_TEXT)}".rstrip()
        out.append({"trailing": f" {body}\n", "own": f"\n{body}\n",
                    "blank": f"\n\n{body}\n", "blank_after": f" {body}\n\n"}[style])
        last = at
    out.append(text[last:])
    return "".join(out)


@st.composite
def commented(draw: st.DrawFn) -> tuple[System, str]:
    """A random model's text with comments (and blank lines) at random boundaries."""
    system = draw(systems())
    return system, sprinkle(draw, format_system(system))


@settings(max_examples=EXAMPLES, deadline=None)
@given(commented())
def test_fmt_keeps_comments_and_model(case: tuple[System, str]) -> None:
    system, text = case
    once = fmt(text)
    assert comments(once) == comments(text), once
    assert model(once) == system
    assert fmt(once) == once


@settings(max_examples=max(10, EXAMPLES // 2), deadline=None)
@given(st.data(), st.sampled_from([None, *MODELS]))
def test_fmt_keeps_comments_in_written_models(data: st.DataObject, path: Path | None) -> None:
    """The same on the bundled models as written (hand-wrapped lists, aligned columns,
    imports) and on the synthesis syntax."""
    source = SYNTH_MODEL if path is None else path.read_text(encoding="utf-8")
    where = "<fmt>" if path is None else str(path)
    text = sprinkle(data.draw, source)
    once = fmt(text, where)
    assert comments(once) == comments(text), once
    assert model(once, where) == model(source, where)
    assert fmt(once, where) == once


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_bundled_models_are_formatted(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fmt", "--check", str(path)]) == 0, capsys.readouterr().out


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_bundled_models_keep_their_comments(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert comments(fmt(text, str(path))) == comments(text)


GOTO_COMMENTED = """\
-- header

import "lib.mh";  -- the library
type T;   -- a type

type U;
processor cpu is  -- head
  scheduling => edf;  -- policy
  -- before end
end cpu;  -- after end

process p is
  -- first port
  o : out event data T {  -- props
    queue_size => 3;  -- three
    overflow => drop_oldest;
  };
attributes  -- attrs
  period => 10 ms;

  nodes => (a => 1 ms,  -- fast
            b => 2 ms);
  offset => 0 ms;
end p;
application app is
  processes p;
  connections  -- wires
    p.o -> p.i { timing => sampled;  -- noisy
    };
  on cpu;
  modes
    initial mode m is  -- the mode
      processes p;  -- all
    end m;
  flows
    flow f : p.o -> p.i {
      latency => 5 ms;  -- tight
    };
end app;
-- the end
"""

GOTO_EXPECTED = """\
-- header

import "lib.mh";  -- the library

type T;  -- a type

type U;

processor cpu is  -- head
  scheduling => edf;  -- policy
  -- before end
end cpu;  -- after end

process p is
  -- first port
  o : out event data T {  -- props
    queue_size => 3;  -- three
    overflow => drop_oldest;
  };
attributes  -- attrs
  period => 10 ms;

  nodes => (
    a => 1 ms,  -- fast
    b => 2 ms
  );
  offset => 0 ns;
end p;

application app is
  processes p;
  connections  -- wires
    p.o -> p.i {
      timing => sampled;  -- noisy
    };
  on cpu;
  modes
    initial mode m is  -- the mode
      processes p;  -- all
    end m;
  flows
    flow f : p.o -> p.i {
      latency => 5 ms;  -- tight
    };
end app;
-- the end
"""


def test_comment_placement(tmp_path: Path) -> None:
    """Each kind of position keeps its comment where a reader expects it."""
    (tmp_path / "lib.mh").write_text("", encoding="utf-8")
    src = tmp_path / "m.mh"
    text = GOTO_COMMENTED.replace("process p is\n", "process p is\n  i : in event data T;\n")
    expected = GOTO_EXPECTED.replace("process p is\n  -- first port\n",
                                     "process p is\n  i : in event data T;\n  -- first port\n")
    src.write_text(text, encoding="utf-8")
    got = fmt(text, str(src))
    assert got == expected
    assert fmt(got, str(src)) == got


def test_fmt_in_place_keeps_comments(tmp_path: Path) -> None:
    src = tmp_path / "m.mh"
    original = (ROOT / "models" / "goto_xy.mh").read_text(encoding="utf-8")
    src.write_text(original.replace("  period => 500 ms;", "  period   =>   500 ms;"),
                   encoding="utf-8")
    assert main(["fmt", "-i", str(src)]) == 0
    assert src.read_text(encoding="utf-8") == original


def test_fmt_in_place_is_all_or_nothing(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    good, bad = tmp_path / "good.mh", tmp_path / "bad.mh"
    good.write_text("type   T;  -- kept\n", encoding="utf-8")
    bad.write_text("type U;\nprocess p is\nattributes\n  period => 10 msec;\nend p;\n",
                   encoding="utf-8")
    before = good.read_bytes(), bad.read_bytes()
    assert main(["fmt", "-i", str(good), str(bad)]) == 1
    assert "[MH311]" in capsys.readouterr().err
    assert (good.read_bytes(), bad.read_bytes()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.mh", "good.mh"]
    assert main(["fmt", "-i", str(good)]) == 0
    assert good.read_text(encoding="utf-8") == "type T;  -- kept\n"


def test_comment_only_and_empty_files() -> None:
    assert fmt("") == ""
    assert fmt("-- only\n\n  -- two   \n") == "-- only\n\n-- two\n"
    assert fmt("type T; -- a\n-- end of file\n") == "type T;  -- a\n-- end of file\n"


def test_blank_lines_before_keywords_stay() -> None:
    src = ("type T;\n\nprocess p is\n  a : in data T;\n\nattributes\n  period => 10 ms;\n"
           "  execution_time => 1 ms;\nend p;\n\napplication x is\n  processes p;\n\n"
           "  connections\n    p.a -> p.a;\nend x;\n")
    assert fmt(src) == src
