"""Alternatives files (``mlab2mh translate --alternatives FILE.toml``): MissionLab
behaviours and their cheaper substitutes, so that a translated mission carries its
choice points (``metah synthesize --objective max-quality`` then picks).

The RT-MLab paper's example replaces ``Near(Object)`` by ``Detect(Object)``. In the CNL
network, ``Near`` is an ``IS_AT_GOAL`` node whose ``have_a_goal`` input is exactly
``Detect``'s network (``IS_AN_OBJECT`` over the object detector), and whose other inputs
(where the object is: ``OBJECT_LOCATION``, ``CLOSEST_OBJECT``, another detector) only
``Near`` needs. A substitute is written as the inputs it *keeps*: the behaviour's node and
every node that only feeds its other inputs form the original option; the substitute
runs without them::

    schema = "mlab2mh-alternatives/1"

    [alternative.near]                   # choice names: near_<node>
    procedure = "IS_AT_GOAL"             # the behaviour's node (Near(Object))
    keep = ["have_a_goal"]               # its substitute: this input (Detect(Object))
    options = ["near", "detect"]         # option names (default: original, substitute)
    quality = [10, 6]                    # qualities of the original and the substitute

Every node of that procedure whose kept inputs come from nodes becomes one ``choice``
with two options: the original's nodes (``nodes ...;``) and the substitute (no extra
node). Connections stay as they are (the substitute's data takes the original's place).
Substitutes that *add* nodes (``GoTo``'s fixed goal for ``MoveTo``) are written as
choices in ``.mh`` directly (``docs/synthesis.md``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.model import Application, System
from metah_py.model.synth import Choice, Option
from metah_py.translate.periods import node_predecessors, upstream_closure
from metah_py.translate.profile import _locate, _Reader, read_toml_file

__all__ = ["Alternative", "apply_alternatives", "load_alternatives"]

SCHEMA = "mlab2mh-alternatives/1"
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@dataclass(frozen=True, slots=True)
class Alternative:
    name: str
    procedure: str
    keep: tuple[str, ...]
    options: tuple[str, str]
    quality: tuple[Fraction, Fraction]
    span: Span


class _AltReader(_Reader):
    unknown_code = codes.ALTERNATIVES_INVALID
    bad_code = codes.ALTERNATIVES_INVALID


def load_alternatives(path: Path, diags: Diagnostics) -> list[Alternative] | None:
    spath = str(path)
    read = read_toml_file(path, diags, codes.ALTERNATIVES_INVALID, "alternatives file")
    if read is None:
        return None
    text, doc = read
    r = _AltReader(spath, _locate(text, spath), diags)
    before = len(diags.errors)
    r.keys(doc, (), {"schema", "alternative"})
    if doc.get("schema", SCHEMA) != SCHEMA:
        diags.error(r.span(("schema",)), codes.ALTERNATIVES_INVALID,
                    f"schema must be \"{SCHEMA}\", not {doc.get('schema')!r}")
    out = []
    for name, spec in (r.table(doc, ("alternative",)) or {}).items():
        key = ("alternative", name)
        if not _IDENT.fullmatch(name) or not isinstance(spec, dict):
            diags.error(r.span(key), codes.ALTERNATIVES_INVALID,
                        f"[alternative.{name}] must be a table named with letters, digits "
                        f"and '_'")
            continue
        r.keys(spec, key, {"procedure", "keep", "options", "quality"})
        proc = spec.get("procedure")
        keep = spec.get("keep", [])
        opts = spec.get("options", ["original", "substitute"])
        qual = spec.get("quality", [1, 0])
        bad = []
        if not isinstance(proc, str):
            bad.append("'procedure' must be a CNL procedure name")
        if not isinstance(keep, list) or not all(isinstance(k, str) for k in keep):
            bad.append("'keep' must be a list of input names")
        if not (isinstance(opts, list) and len(opts) == 2
                and all(isinstance(o, str) and _IDENT.fullmatch(o) for o in opts)
                and opts[0] != opts[1]):
            bad.append("'options' must be two different identifiers")
        if not (isinstance(qual, list) and len(qual) == 2
                and all(isinstance(x, int | float) and not isinstance(x, bool)
                        for x in qual)):
            bad.append("'quality' must be two numbers")
        for b in bad:
            diags.error(r.span(key), codes.ALTERNATIVES_INVALID, f"[alternative.{name}]: {b}")
        if bad:
            continue
        out.append(Alternative(name, str(proc), tuple(keep), (opts[0], opts[1]),
                               (Fraction(str(qual[0])), Fraction(str(qual[1]))), r.span(key)))
    if len(diags.errors) > before:
        return None
    return out


def apply_alternatives(system: System, net: object, node_ids: dict[str, str],
                       members: dict[str, tuple[str, ...]], alts: list[Alternative]
                       ) -> tuple[System, int]:
    """The model with one choice per instance of every alternative; ``node_ids`` maps
    MissionLab node names to ``.mh`` node names and ``members`` processes to the original
    nodes they run. Returns the model and the number of choices added."""
    from metah_py.translate.network import Network

    assert isinstance(net, Network)
    preds = node_predecessors(net)
    consumers: dict[str, set[str]] = {n.name: set() for n in net.nodes}
    for dst, srcs in preds.items():
        for s in srcs:
            consumers[s].add(dst)
    process_of = {orig: p for p, nodes in members.items() for orig in nodes}
    app = system.applications[0]
    used = {c.name for c in app.choices} | {p for p in app.processes}
    choices: list[Choice] = []
    taken: set[str] = set()
    for alt in alts:
        for n in net.nodes:
            if n.proc != alt.procedure:
                continue
            links = net.inputs_of(n.name)
            kept = [lk.source.node for lk in links if lk.input in alt.keep
                    and lk.source.node is not None]
            if len(kept) < len(alt.keep):
                continue  # a constant where the substitute's input should be: not this one
            keep_closure = upstream_closure(preds, [k for k in kept if k is not None])
            others = [lk.source.node for lk in links if lk.input not in alt.keep
                      and lk.source.node is not None]
            owned = _exclusive(n.name, [o for o in others if o is not None], preds,
                               consumers, keep_closure | taken)
            taken |= owned
            pairs = tuple(sorted((process_of[x], node_ids[x]) for x in owned
                                 if x in process_of))
            if not pairs:
                continue
            cname = _fresh(f"{alt.name}_{node_ids[n.name]}", used)
            used.add(cname)
            choices.append(Choice(cname, (
                Option(alt.options[0], (), pairs, alt.quality[0], _num(alt.quality[0])),
                Option(alt.options[1], (), (), alt.quality[1], _num(alt.quality[1])),
            )))
    if not choices:
        return system, 0
    new_app: Application = replace(app, choices=(*app.choices, *choices))
    return replace(system, applications=(new_app, *system.applications[1:])), len(choices)


def _exclusive(root: str, inputs: list[str], preds: dict[str, list[str]],
               consumers: dict[str, set[str]], excluded: set[str]) -> set[str]:
    """``root`` and the nodes upstream of ``inputs`` whose every consumer is already in
    the set (they feed nothing but the behaviour): what leaves with it."""
    owned = {root}
    cands = upstream_closure(preds, inputs) - excluded - {root}
    changed = True
    while changed:
        changed = False
        for x in sorted(cands - owned):
            if consumers.get(x) and consumers[x] <= owned:
                owned.add(x)
                changed = True
    return owned


def _fresh(base: str, used: set[str]) -> str:
    cand, k = base, 1
    while cand in used:
        k += 1
        cand = f"{base}_{k}"
    return cand


def _num(q: Fraction) -> str:
    from metah_py.lang.quantities import exact_decimal

    return exact_decimal(q) or str(float(q))
