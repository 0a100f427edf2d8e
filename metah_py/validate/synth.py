"""Checks of the synthesis constructs: names, dimensions, choices (every problem, located).

Called by :func:`metah_py.validate.validate` for every application.
"""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.lang.quantities import UNITS, describe_dim
from metah_py.model import Application, Process, Scheduling
from metah_py.model.synth import ATTRIBUTES, Attr, Constant, Dim, Expr, Name, Parameter, walk
from metah_py.validate.expr import DimensionError, dim_of, evaluate

__all__ = ["check_application", "constant_values", "exclusive_options", "quantity_dims"]


def exclusive_options(app: Application) -> frozenset[tuple[str, str]]:
    """Pairs of processes that belong to different options of one choice (they never run
    together), both orders."""
    out: set[tuple[str, str]] = set()
    for c in app.choices:
        for i, a in enumerate(c.options):
            for b in c.options[i + 1:]:
                for p in a.processes:
                    for q in b.processes:
                        out.add((p, q))
                        out.add((q, p))
    return frozenset(out)


def quantity_dims(app: Application) -> dict[str, Dim]:
    """Dimensions of the constants and parameters of a validated application."""
    dims: dict[str, Dim] = {}
    for p in app.parameters:
        dims[p.name] = dim_of(p.low, dims)
    pending = {c.name: c for c in app.constants}

    def resolve(name: str) -> Dim:
        if name not in dims:
            c = pending[name]
            for n in _names(c.value):
                if n in pending and n not in dims:
                    resolve(n)
            dims[name] = dim_of(c.value, dims)
        return dims[name]

    for name in pending:
        resolve(name)
    return dims


def constant_values(app: Application) -> dict[str, Fraction]:
    """Exact values of the constants of a validated application (SI units)."""
    values: dict[str, Fraction] = {}
    pending = {c.name: c for c in app.constants}

    def resolve(name: str) -> Fraction:
        if name not in values:
            c = pending[name]
            for n in _names(c.value):
                if n in pending and n not in values:
                    resolve(n)
            v = evaluate(c.value, values, _no_attr)
            assert v is not None, "validated constants are defined"
            values[name] = v
        return values[name]

    for name in pending:
        resolve(name)
    return values


def _no_attr(process: str, attr: str) -> Fraction | None:
    raise AssertionError("a constant uses no process attribute")


def _names(e: Expr) -> list[str]:
    return [x.name for x in walk(e) if isinstance(x, Name)]


def check_application(app: Application, procs: Mapping[str, Process],
                      processors: Mapping[str, object], diags: Diagnostics) -> None:
    members = _choices(app, procs, diags)
    dims = _quantities(app, diags)
    for c in app.constraints:
        _constraint_dims(c.left, c.right, c.op, dims, members, procs, app, diags, c.span)
    seen: dict[str, Span] = {}
    for c in app.constraints:
        if c.name in seen:
            diags.error(c.span, codes.DUPLICATE,
                        f"duplicate constraint '{c.name}' (first declared at {seen[c.name]})")
        seen.setdefault(c.name, c.span)
    _harmonic(app, procs, members, diags)
    for name in members:
        p = procs.get(name)
        if p is None or not p.priority_free:
            continue
        cpu = processors.get(app.processor_of(name) or "")
        sched = getattr(cpu, "scheduling", None)
        if sched is not None and sched is not Scheduling.FIXED_PRIORITY:
            diags.warning(p.attr_spans.get("priority", p.span), codes.PRIORITY_FREE_IGNORED,
                          f"'priority => free' on process '{name}' has no effect: processor "
                          f"'{app.processor_of(name)}' schedules by {sched.value}")


def _choices(app: Application, procs: Mapping[str, Process], diags: Diagnostics) -> set[str]:
    """Checks the choices; returns every member process (fixed and optional)."""
    members = set(app.processes)
    owner: dict[str, str] = {}
    node_owner: dict[tuple[str, str], str] = {}
    choice_names: dict[str, Span] = {}
    for c in app.choices:
        option_names: dict[str, Span] = {}
        if c.name in choice_names:
            diags.error(c.span, codes.DUPLICATE,
                        f"duplicate choice '{c.name}' (first declared at {choice_names[c.name]})")
        choice_names.setdefault(c.name, c.span)
        if len(c.options) < 2:
            diags.error(c.span, codes.BAD_CHOICE,
                        f"choice '{c.name}' has {len(c.options)} option; a choice needs at "
                        f"least two")
        for o in c.options:
            if o.name in option_names:
                diags.error(o.span, codes.DUPLICATE,
                            f"duplicate option '{o.name}' (first declared at "
                            f"{option_names[o.name]})")
            option_names.setdefault(o.name, o.span)
            for p in o.processes:
                where = o.ref_spans.get(p, o.span)
                if p not in procs:
                    diags.error(where, codes.UNRESOLVED, f"unknown process '{p}'")
                elif p in app.processes:
                    diags.error(where, codes.BAD_CHOICE,
                                f"process '{p}' is listed in 'processes' and in option "
                                f"'{o.name}': an option's processes join the application only "
                                f"when it is chosen; remove it from 'processes'")
                elif p in owner:
                    diags.error(where, codes.BAD_CHOICE,
                                f"process '{p}' belongs to options '{owner[p]}' and '{o.name}'")
                else:
                    owner[p] = o.name
                    members.add(p)
    for c in app.choices:
        for o in c.options:
            for pname, nname in o.nodes:
                where = o.ref_spans.get(f"{pname}.{nname}", o.span)
                proc = procs.get(pname)
                if proc is None:
                    diags.error(where, codes.UNRESOLVED, f"unknown process '{pname}'")
                elif pname not in members:
                    diags.error(where, codes.NOT_IN_APPLICATION,
                                f"process '{pname}' is not part of application '{app.name}'")
                elif proc.node(nname) is None:
                    diags.error(where, codes.UNRESOLVED,
                                f"process '{pname}' has no node '{nname}'")
                elif (pname, nname) in node_owner:
                    diags.error(where, codes.BAD_CHOICE,
                                f"node '{pname}.{nname}' belongs to options "
                                f"'{node_owner[(pname, nname)]}' and '{o.name}'")
                else:
                    node_owner[(pname, nname)] = o.name
    _interchangeable(app, owner, diags)
    return members


def _interchangeable(app: Application, owner: dict[str, str], diags: Diagnostics) -> None:
    """The options of a choice must feed the same in-ports of the processes outside it."""
    for c in app.choices:
        inside = {p for o in c.options for p in o.processes}
        fed: dict[str, set[str]] = {o.name: set() for o in c.options}
        for conn in app.connections:
            if conn.src_process in inside and conn.dst_process not in inside:
                fed[owner[conn.src_process]].add(f"{conn.dst_process}.{conn.dst_port}")
        if not any(o.processes for o in c.options):
            continue
        every = set().union(*fed.values())
        for o in c.options:
            missing = sorted(every - fed[o.name])
            if missing:
                diags.error(o.span, codes.NOT_INTERCHANGEABLE,
                            f"option '{o.name}' of choice '{c.name}' does not feed "
                            f"{', '.join(missing)}, which another option feeds: options must "
                            f"be interchangeable (connect its processes to the same in-ports)")


def _quantities(app: Application, diags: Diagnostics) -> dict[str, Dim]:
    """Checks constants and parameters; returns the dimensions of those that are sound."""
    dims: dict[str, Dim] = {}
    declared: dict[str, Span] = {}
    params = {p.name for p in app.parameters}
    items: list[Constant | Parameter] = [*app.constants, *app.parameters]
    for item in items:
        if item.name in declared:
            diags.error(item.span, codes.DUPLICATE,
                        f"duplicate quantity '{item.name}' (first declared at "
                        f"{declared[item.name]})")
        declared.setdefault(item.name, item.span)
        if item.name in UNITS:
            diags.error(item.span, codes.UNIT_NAME_CLASH,
                        f"'{item.name}' is a unit; give the {type(item).__name__.lower()} "
                        f"another name")
    # constants: evaluated in dependency order, cycles reported
    consts = {c.name: c for c in app.constants}
    values: dict[str, Fraction] = {}
    state: dict[str, str] = {}

    def constant(name: str) -> bool:
        if state.get(name) == "done":
            return name in values
        if state.get(name) == "busy":
            diags.error(consts[name].span, codes.NOT_CONSTANT,
                        f"constant '{name}' is defined in terms of itself")
            return False
        state[name] = "busy"
        c = consts[name]
        ok = True
        for x in walk(c.value):
            if isinstance(x, Attr):
                diags.error(x.span, codes.NOT_CONSTANT,
                            f"constant '{name}' uses '{x.process}.{x.attr}': a constant "
                            f"cannot depend on the schedule")
                ok = False
            elif isinstance(x, Name):
                if x.name in params:
                    diags.error(x.span, codes.NOT_CONSTANT,
                                f"constant '{name}' uses parameter '{x.name}': a constant "
                                f"cannot depend on a free parameter")
                    ok = False
                elif x.name in consts:
                    ok = constant(x.name) and ok
        state[name] = "done"
        if not ok:
            return False
        try:
            dims[name] = dim_of(c.value, dims)
        except DimensionError as exc:
            diags.error(exc.span, exc.code, f"constant '{name}': {exc}")
            return False
        v = evaluate(c.value, values, _no_attr)
        if v is None:
            diags.error(c.span, codes.DIVISION_BY_ZERO,
                        f"constant '{name}' divides by zero")
            return False
        values[name] = v
        return True

    for name in consts:
        constant(name)
    for p in app.parameters:
        _parameter(p, dims, values, params, diags)
    return dims


def _parameter(p: Parameter, dims: dict[str, Dim], values: dict[str, Fraction],
               params: set[str], diags: Diagnostics) -> None:
    bounds: list[tuple[str, Expr]] = [("low", p.low), ("high", p.high)]
    if p.step is not None:
        bounds.append(("step", p.step))
    got: dict[str, tuple[Fraction, Dim]] = {}
    for label, e in bounds:
        bad = False
        for x in walk(e):
            if isinstance(x, Attr) or (isinstance(x, Name) and x.name in params):
                shown = f"{x.process}.{x.attr}" if isinstance(x, Attr) else x.name
                diags.error(x.span, codes.NOT_CONSTANT,
                            f"parameter '{p.name}': its {label} bound uses '{shown}'; bounds "
                            f"are constant")
                bad = True
        if bad:
            continue
        try:
            d = dim_of(e, dims)
        except DimensionError as exc:
            diags.error(exc.span, exc.code, f"parameter '{p.name}': {exc}")
            continue
        v = evaluate(e, values, _no_attr)
        if v is None:
            diags.error(p.span, codes.DIVISION_BY_ZERO,
                        f"parameter '{p.name}': its {label} bound divides by zero")
            continue
        got[label] = (v, d)
    if "low" not in got or "high" not in got:
        return
    (lo, dlo), (hi, dhi) = got["low"], got["high"]
    if dlo != dhi:
        diags.error(p.span, codes.DIMENSION,
                    f"parameter '{p.name}': its bounds are {describe_dim(dlo)} and "
                    f"{describe_dim(dhi)}")
        return
    if lo > hi:
        diags.error(p.span, codes.BAD_PARAMETER,
                    f"parameter '{p.name}': the low bound exceeds the high bound")
        return
    if "step" in got:
        st, dst = got["step"]
        if dst != dlo:
            diags.error(p.span, codes.DIMENSION,
                        f"parameter '{p.name}': the step is {describe_dim(dst)}, the bounds "
                        f"{describe_dim(dlo)}")
            return
        if st <= 0:
            diags.error(p.span, codes.BAD_PARAMETER,
                        f"parameter '{p.name}': the step must be positive")
            return
    dims[p.name] = dlo


def _constraint_dims(left: Expr, right: Expr, op: str, dims: Mapping[str, Dim],
                     members: set[str], procs: Mapping[str, Process], app: Application,
                     diags: Diagnostics, span: Span) -> None:
    ok = True
    declared = {c.name for c in app.constants} | {p.name for p in app.parameters}
    for side in (left, right):
        for x in walk(side):
            if isinstance(x, Attr):
                if x.process not in procs:
                    diags.error(x.span, codes.UNKNOWN_QUANTITY,
                                f"unknown process '{x.process}'")
                    ok = False
                elif x.process not in members:
                    diags.error(x.span, codes.NOT_IN_APPLICATION,
                                f"process '{x.process}' is not part of application "
                                f"'{app.name}'")
                    ok = False
                if x.attr not in ATTRIBUTES:
                    diags.error(x.span, codes.UNKNOWN_PROCESS_ATTRIBUTE,
                                f"'{x.process}.{x.attr}': an expression can use "
                                f"{', '.join('.' + a for a in ATTRIBUTES)} of a process")
                    ok = False
            elif isinstance(x, Name) and x.name in declared and x.name not in dims:
                ok = False  # its declaration is already reported
    if not ok:
        return
    try:
        dl, dr = dim_of(left, dims), dim_of(right, dims)
    except DimensionError as exc:
        diags.error(exc.span, exc.code, str(exc))
        return
    if dl != dr:
        diags.error(span, codes.DIMENSION,
                    f"cannot compare {describe_dim(dl)} with {describe_dim(dr)}")


def _harmonic(app: Application, procs: Mapping[str, Process], members: set[str],
              diags: Diagnostics) -> None:
    for h in app.harmonic:
        names = h.processes if h.processes is not None else tuple(sorted(members))
        for n in names:
            p = procs.get(n)
            if p is None:
                diags.error(h.span, codes.UNRESOLVED, f"unknown process '{n}'")
            elif n not in members:
                diags.error(h.span, codes.NOT_IN_APPLICATION,
                            f"process '{n}' is not part of application '{app.name}'")
            elif p.period_domain is not None and not p.period_domain.finite:
                diags.error(p.period_domain.span, codes.HARMONIC_INFINITE,
                            f"process '{n}' has a period range without 'step', but "
                            f"'harmonic' (at {h.span}) needs finite period choices: add "
                            f"'step' or use 'one of (...)'")
