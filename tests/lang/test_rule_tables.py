"""Every front end's dispatch table covers exactly the alternatives of its grammar rule.

The three textX front ends (``.mh``, CNL, CDL) dispatch on the rule that made a textX
object through :class:`~metah_py.lang.textx_boundary.RuleTable`. This test reads each
grammar and checks that a table's handled and ``rest`` rules are exactly the concrete
alternatives of its choice rule, so a grammar change cannot silently bypass lowering.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import pytest
from textx import metamodel_from_file

import metah_py.lang.lower
import metah_py.translate.cdl.parse
import metah_py.translate.cnl  # noqa: F401
from metah_py.lang.textx_boundary import RULE_TABLES, RuleTable
from metah_py.resources import grammar


@cache
def _metamodel(name: str) -> Any:
    return metamodel_from_file(str(grammar(name)))


def _concrete(cls: Any) -> set[str]:
    """The concrete rules under a choice rule (abstract alternatives expanded)."""
    subs = getattr(cls, "_tx_inh_by", None) or []
    if not subs:
        return {cls.__name__}
    out: set[str] = set()
    for sub in subs:
        out |= _concrete(sub)
    return out


def test_every_front_end_registers_its_tables() -> None:
    seen = {(t.grammar, t.rule) for t in RULE_TABLES}
    assert {("metah.tx", "Decl"), ("metah.tx", "AppItem"), ("metah.tx", "SynthItem"),
            ("metah.tx", "Primary"), ("cnl.tx", "Item"), ("cnl.tx", "SourceRef"),
            ("cdl.tx", "Stmt"), ("cdl.tx", "Param"), ("cdl.tx", "AgentBody"),
            ("cdl.tx", "Item"), ("cdl.tx", "Rhs")} <= seen


@pytest.mark.parametrize("table", RULE_TABLES, ids=lambda t: f"{t.grammar}:{t.rule}")
def test_table_covers_exactly_the_rule_alternatives(table: RuleTable[Any]) -> None:
    mm = _metamodel(table.grammar)
    alternatives = _concrete(mm[table.rule])
    handled = set(table.handlers) | set(table.rest)
    assert handled == alternatives, (
        f"{table.grammar} {table.rule}: missing {sorted(alternatives - handled)}, "
        f"not in the grammar {sorted(handled - alternatives)}")
    assert not set(table.handlers) & set(table.rest)


def test_an_unlisted_rule_is_an_internal_error_not_a_silent_skip() -> None:
    class Stranger:  # a textX object of a rule the table does not know
        pass

    table = next(t for t in RULE_TABLES if (t.grammar, t.rule) == ("metah.tx", "AppItem"))
    with pytest.raises(KeyError, match="no handler for AppItem alternative Stranger"):
        table.get(Stranger())
    prop = type("Prop", (), {})()
    assert table.get(prop) is None  # a rest rule: handled by the caller
    with pytest.raises(KeyError, match="Prop is not handled here"):
        table[prop]
