"""The CNL reader never raises: any text gives a network or located diagnostics."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.translate import cnl

DATA = Path(__file__).parent / "data"
TOKENS = ["node", "nend", "is", "with", "=", ";", ":", "a", "$b", "P", "{1}", "'c'", '"s"',
          "|d|", "procedure", "nprocedure", "list", "body", "header", "once", "pend",
          "modulename", "module", "/*", "*/", "//", "#include", "\n", " ", "1.5", "-"]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_token_soup_never_raises(tokens: list[str]) -> None:
    d = Diagnostics()
    net = cnl.read_network_text(" ".join(tokens), "soup.cnl", d)
    assert net is not None or d.has_errors


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=0, max_value=2000))
def test_every_truncation_of_a_real_file(cut: int) -> None:
    text = (DATA / "fsa_patrol.cnl").read_text()
    d = Diagnostics()
    net = cnl.read_network_text(text[: cut * len(text) // 2000], "cut.cnl", d)
    assert net is not None or all(x.span.line >= 1 for x in d.errors)


def test_pend_with_trailing_comment() -> None:
    text = "modulename = r;\nprocedure int P with int a;\nbody\n  return a;\npend // P\n"
    d = Diagnostics()
    assert cnl.read_network_text(text, "x.cnl", d) is not None, [x.render() for x in d]
