"""fmt cases found by random seeds of tests/lang/test_fmt.py, kept as fixed examples."""

from __future__ import annotations

from tests.lang.test_fmt import comments, fmt


def test_blank_line_after_a_comment_inside_an_opened_list_is_stable() -> None:
    """``--hypothesis-seed=4``: a comment after ``nodes =>``, a blank line, then ``(``
    with a trailing comment: fmt put the blank line after the second comment, and a second
    fmt dropped it (the blank right above the first node was not seen)."""
    src = ("process p is\nattributes\n  period => 10 ms;\n  nodes => -- c0\n\n ( -- c1\n"
           "a => 1 ms, b => 2 ms);\nend p;\n")
    once = fmt(src)
    assert comments(once) == comments(src)
    assert fmt(once) == once
