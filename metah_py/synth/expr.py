"""Meaning of constraint expressions: moved to :mod:`metah_py.validate.expr` (validation
checks their dimensions before any synthesis runs); re-exported here for the synthesis."""

from metah_py.validate.expr import (
    NS_PER_S,
    DimensionError,
    attrs_used,
    compare,
    dim_of,
    evaluate,
    names_used,
)

__all__ = ["NS_PER_S", "DimensionError", "attrs_used", "compare", "dim_of", "evaluate",
           "names_used"]
