"""Hardware files (``mlab2mh translate --hardware ROBOT.toml``): critical-node periods
deduced from the robot's hardware through constraints, instead of typed into the profile.

The RT-MLab paper's "Future Work": "functions relating robot parameters to process
periods", e.g. the sonar must be read often enough for the robot to stop within its
range, ``d >= v * 2p + v^2 / (2a)``. A hardware file states the robot's quantities and,
per critical procedure (or node), the constraint its period must meet and the periods
to choose from; the translator takes the **longest** period that meets it (the least
processor load; judged exactly, in rational arithmetic) and writes the constants and
the constraint into the model, where ``metah analyze`` judges it again::

    schema = "mlab2mh-hardware/1"

    [constants]                      # .mh quantities: a number and a unit
    sonar_range = "3 m"
    max_speed = "0.5 m/s"
    decel = "0.5 m/s^2"

    [deduce.stopping]                # the constraint's name in the model
    procedure = "DETECT_OBSTACLES"   # or node = "$AN_3210"
    periods = "10 ms .. 1 s step 10 ms"   # or "one of (50 ms, 100 ms, 200 ms)"
    constraint = "sonar_range >= max_speed * 2 * period + max_speed^2 / (2 * decel)"

Values and constraints use the ``.mh`` expression syntax (``docs/language.md``);
``period`` names the deduced period. Errors are located at their key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.lang import load_text
from metah_py.lang.printer_synth import expr as expr_text
from metah_py.lang.quantities import UNITS
from metah_py.lang.times import format_time
from metah_py.model.synth import (
    TIME,
    Attr,
    BinOp,
    Constant,
    Constraint,
    Expr,
    Name,
    Neg,
    PeriodDomain,
    Pow,
)
from metah_py.synth.expr import NS_PER_S, DimensionError, compare, dim_of, evaluate
from metah_py.translate.profile import _locate, _Reader, read_toml_file

__all__ = ["Deduction", "Hardware", "deduce", "load_hardware", "place"]

SCHEMA = "mlab2mh-hardware/1"


@dataclass(frozen=True, slots=True)
class Deduction:
    name: str
    procedure: str | None
    node: str | None
    domain: PeriodDomain
    constraint: Constraint
    """With the Name ``period`` for the deduced period."""
    span: Span
    period_ns: int = 0
    """The longest period of the domain that meets the constraint (after :func:`deduce`)."""


@dataclass(frozen=True, slots=True)
class Hardware:
    constants: tuple[Constant, ...]
    values: dict[str, Fraction]
    dims: dict[str, tuple[int, int]]
    deductions: tuple[Deduction, ...]
    path: str


class _HwReader(_Reader):
    unknown_code = codes.HARDWARE_INVALID
    bad_code = codes.HARDWARE_INVALID


def load_hardware(path: Path, diags: Diagnostics) -> Hardware | None:
    spath = str(path)
    read = read_toml_file(path, diags, codes.HARDWARE_INVALID, "hardware file")
    if read is None:
        return None
    text, doc = read
    r = _HwReader(spath, _locate(text, spath), diags)
    before = len(diags.errors)
    r.keys(doc, (), {"schema", "constants", "deduce"})
    if doc.get("schema", SCHEMA) != SCHEMA:
        diags.error(r.span(("schema",)), codes.HARDWARE_INVALID,
                    f"schema must be \"{SCHEMA}\", not {doc.get('schema')!r}")
    consts = r.table(doc, ("constants",)) or {}
    deduce_tab = r.table(doc, ("deduce",)) or {}
    items: list[tuple[str, tuple[str, ...], str]] = []  # (kind, key, text)
    for name, value in consts.items():
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or name in UNITS \
                or name == "period":
            diags.error(r.span(("constants", name)), codes.HARDWARE_INVALID,
                        f"constant '{name}': use letters, digits and '_' (not a unit, not "
                        f"'period')")
            continue
        if not isinstance(value, str):
            diags.error(r.span(("constants", name)), codes.HARDWARE_INVALID,
                        f"constant '{name}' must be a string such as \"3 m\"")
            continue
        items.append(("constant", ("constants", name), f"constant {name} => {value};"))
    specs: list[tuple[str, dict[str, object]]] = []
    for name, spec in deduce_tab.items():
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or name in UNITS:
            diags.error(r.span(("deduce", name)), codes.HARDWARE_INVALID,
                        f"[deduce.{name}]: the name becomes the constraint's name in the "
                        f"model: use letters, digits and '_' (and not a unit)")
            continue
        if not isinstance(spec, dict):
            diags.error(r.span(("deduce", name)), codes.HARDWARE_INVALID,
                        f"[deduce.{name}] must be a table")
            continue
        r.keys(spec, ("deduce", name), {"procedure", "node", "periods", "constraint"})
        ok = True
        for key in ("periods", "constraint"):
            if not isinstance(spec.get(key), str):
                diags.error(r.span(("deduce", name, key)), codes.HARDWARE_INVALID,
                            f"[deduce.{name}] needs '{key}' as a string")
                ok = False
        if (spec.get("procedure") is None) == (spec.get("node") is None) or not all(
                isinstance(spec.get(k), str) for k in ("procedure", "node")
                if spec.get(k) is not None):
            diags.error(r.span(("deduce", name)), codes.HARDWARE_INVALID,
                        f"[deduce.{name}] needs exactly one of 'procedure' and 'node'")
            ok = False
        if ok:
            specs.append((name, spec))
            items.append(("constraint", ("deduce", name, "constraint"),
                          f"constraint {name}: {spec['constraint']};"))
            items.append(("periods", ("deduce", name, "periods"),
                          f"process p_{name} is attributes period => {spec['periods']}; "
                          f"execution_time => 1 ns; end p_{name};"))
    if len(diags.errors) > before:
        return None
    return _parse(items, specs, r, spath, diags)


def _parse(items: list[tuple[str, tuple[str, ...], str]],
           specs: list[tuple[str, dict[str, object]]], r: _HwReader, path: str,
           diags: Diagnostics) -> Hardware | None:
    """Read the values with the ``.mh`` parser (one line each, so that a diagnostic maps
    back to its key)."""
    procs = [t for k, _, t in items if k == "periods"]
    app = [t for k, _, t in items if k != "periods"]
    text = "\n".join(procs) + "\napplication hw is\n" + "\n".join(app) + "\nend hw;\n"
    where = [key for k, key, _ in items if k == "periods"] + [None] + \
        [key for k, key, _ in items if k != "periods"]
    inner = Diagnostics()
    system = load_text(text, "<hardware>", inner)
    ok = True
    for d in inner.errors:
        line = d.span.line - 1
        key = where[line] if 0 <= line < len(where) else None
        span = r.span(key) if key is not None else Span(path, 1, 1)
        diags.error(span, codes.HARDWARE_EXPRESSION, d.message)
        ok = False
    if system is None or not ok:
        return None
    app_m = system.applications[0]
    values: dict[str, Fraction] = {}
    dims: dict[str, tuple[int, int]] = {}
    for c in app_m.constants:
        try:
            dims[c.name] = dim_of(c.value, dims)
        except DimensionError as exc:
            diags.error(r.span(("constants", c.name)), codes.HARDWARE_EXPRESSION,
                        f"constant '{c.name}': {exc}")
            ok = False
            continue
        v = evaluate(c.value, values, _no_attr)
        if v is None:
            diags.error(r.span(("constants", c.name)), codes.HARDWARE_EXPRESSION,
                        f"constant '{c.name}' divides by zero")
            ok = False
            continue
        values[c.name] = v
    domains = {p.name[2:]: p.period_domain for p in system.processes}
    deductions = []
    for (name, spec), con in zip(specs, app_m.constraints, strict=True):
        span = r.span(("deduce", name, "constraint"))
        env = {**dims, "period": TIME}
        try:
            left, right = dim_of(con.left, env), dim_of(con.right, env)
        except DimensionError as exc:
            diags.error(span, codes.HARDWARE_EXPRESSION, f"[deduce.{name}]: {exc}")
            ok = False
            continue
        if left != right:
            diags.error(span, codes.HARDWARE_EXPRESSION,
                        f"[deduce.{name}]: the two sides of the constraint differ in "
                        f"dimension")
            ok = False
            continue
        dom = domains.get(name)
        if dom is None:
            diags.error(r.span(("deduce", name, "periods")), codes.HARDWARE_EXPRESSION,
                        f"[deduce.{name}]: 'periods' must be a choice or a range, e.g. "
                        f"\"10 ms .. 1 s step 10 ms\"")
            ok = False
            continue
        deductions.append(Deduction(name, spec.get("procedure"),  # type: ignore[arg-type]
                                    spec.get("node"), dom, con, span))  # type: ignore[arg-type]
    if not ok:
        return None
    return Hardware(app_m.constants, values, dims, tuple(deductions), path)


def _no_attr(process: str, attr: str) -> Fraction | None:
    return None


def deduce(hw: Hardware, diags: Diagnostics) -> Hardware | None:
    """Each deduction's longest period that meets its constraint (exactly)."""
    out = []
    for d in hw.deductions:
        dom = d.domain
        cands = list(dom.enumerate()) if dom.finite else None
        if cands is None:
            diags.error(d.span, codes.HARDWARE_EXPRESSION,
                        f"[deduce.{d.name}]: 'periods' needs finite choices (add 'step')")
            return None
        chosen = None
        for v in sorted(cands, reverse=True):
            values = {**hw.values, "period": Fraction(v, NS_PER_S)}
            left = evaluate(d.constraint.left, values, _no_attr)
            right = evaluate(d.constraint.right, values, _no_attr)
            if compare(d.constraint.op, left, right):
                chosen = v
                break
        if chosen is None:
            shortest = min(cands)
            diags.error(d.span, codes.HARDWARE_NO_PERIOD,
                        f"[deduce.{d.name}]: no period in the choices meets "
                        f"'{expr_text(d.constraint.left)} {d.constraint.op} "
                        f"{expr_text(d.constraint.right)}', not even the shortest "
                        f"({format_time(shortest)}): the hardware cannot support it")
            return None
        out.append(Deduction(d.name, d.procedure, d.node, d.domain, d.constraint, d.span,
                             chosen))
    return Hardware(hw.constants, hw.values, hw.dims, tuple(out), hw.path)


def _substitute(e: Expr, process: str) -> Expr:
    if isinstance(e, Name) and e.name == "period":
        return Attr(process, "period", e.span)
    if isinstance(e, Neg):
        return Neg(_substitute(e.operand, process), e.span)
    if isinstance(e, Pow):
        return Pow(_substitute(e.base, process), e.exponent, e.span)
    if isinstance(e, BinOp):
        return BinOp(e.op, _substitute(e.left, process), _substitute(e.right, process), e.span)
    return e


def place(hw: Hardware, processes: list[tuple[str, str]]
          ) -> tuple[tuple[Constant, ...], tuple[Constraint, ...]]:
    """The constants and the constraints for the model: ``processes`` lists
    ``(deduction name, .mh process of its node)``; ``period`` becomes that process's."""
    cons = []
    count: dict[str, int] = {}
    for name, _ in processes:
        count[name] = count.get(name, 0) + 1
    seen: dict[str, int] = {}
    for name, proc in processes:
        d = next(x for x in hw.deductions if x.name == name)
        seen[name] = seen.get(name, 0) + 1
        label = name if count[name] == 1 else f"{name}_{seen[name]}"
        cons.append(Constraint(label, _substitute(d.constraint.left, proc), d.constraint.op,
                               _substitute(d.constraint.right, proc)))
    return hw.constants, tuple(cons)
