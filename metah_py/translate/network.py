"""The per-robot CNL node network: the common currency of the MissionLab translator.

Both front ends produce it (CDL expansion and the CNL reader), and the back end
(periods, grouping, modes, ``.mh`` emission) consumes it. Its shape follows the
``expected/*.json`` schema of the shared corpus (``cnlnet2json/1``, FORMATS.md §8), so
an expected network can be loaded into the same classes and compared structurally.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from metah_py.diagnostics import NO_SPAN, Span


@dataclass(frozen=True, slots=True)
class Source:
    """Where a node input comes from: another node, or a verbatim constant (``{0.5}``)."""

    node: str | None = None
    const: str | None = None

    def to_json(self) -> dict[str, str]:
        if self.node is not None:
            return {"node": self.node}
        return {"const": self.const or ""}


@dataclass(frozen=True, slots=True)
class Link:
    """One input line of a node: ``<input> = <source>;``. List inputs repeat, in order."""

    node: str
    input: str
    source: Source

    def to_json(self) -> dict[str, Any]:
        return {"node": self.node, "input": self.input, "source": self.source.to_json()}


@dataclass(frozen=True, slots=True)
class NetNode:
    name: str
    proc: str
    desc: str | None = None
    span: Span = NO_SPAN

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "proc": self.proc, "desc": self.desc}


@dataclass(frozen=True, slots=True)
class ProcInput:
    name: str
    type: str
    list: bool = False


@dataclass(frozen=True, slots=True)
class Procedure:
    """A procedure defined in the network file (the generated FSA procedures)."""

    name: str
    kind: str
    output: str
    inputs: tuple[ProcInput, ...] = ()
    sections: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "output": self.output,
            "inputs": [{"name": i.name, "type": i.type, "list": i.list} for i in self.inputs],
            "sections": list(self.sections),
        }


@dataclass(frozen=True, slots=True)
class FsaState:
    index: int
    name: str
    label: str
    task: str
    behaviour: str
    triggers: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "name": self.name,
            "label": self.label,
            "task": self.task,
            "behaviour": self.behaviour,
            "triggers": list(self.triggers),
        }


@dataclass(frozen=True, slots=True)
class FsaRule:
    from_state: str
    to_state: str
    trigger: str
    trigger_index: int
    priority: int

    def to_json(self) -> dict[str, Any]:
        return {
            "from": self.from_state,
            "to": self.to_state,
            "trigger": self.trigger,
            "trigger_index": self.trigger_index,
            "priority": self.priority,
        }


@dataclass(frozen=True, slots=True)
class Fsa:
    node: str
    proc: str
    desc: str | None
    society: tuple[str, ...]
    triggers: tuple[str, ...]
    states: tuple[FsaState, ...]
    rules: tuple[FsaRule, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "node": self.node,
            "proc": self.proc,
            "desc": self.desc,
            "society": list(self.society),
            "triggers": list(self.triggers),
            "states": [s.to_json() for s in self.states],
            "rules": [r.to_json() for r in self.rules],
        }


@dataclass(frozen=True, slots=True)
class Network:
    """One robot's flat dataflow network (one CNL file)."""

    module: str
    nodes: tuple[NetNode, ...]
    links: tuple[Link, ...]
    fsas: tuple[Fsa, ...] = ()
    modules: tuple[str, ...] = ()
    procedures: tuple[Procedure, ...] = ()
    includes: tuple[str, ...] = ("cnl.inc",)
    # For translated missions: where the network came from (CDL or CNL file).
    origin: Span = field(default=NO_SPAN, compare=False)

    def node(self, name: str) -> NetNode:
        for n in self.nodes:
            if n.name == name:
                return n
        raise KeyError(name)

    def inputs_of(self, name: str) -> list[Link]:
        return [lk for lk in self.links if lk.node == name]

    def to_json(self) -> dict[str, Any]:
        """The ``expected/*.json`` schema (``sig``/``counts`` omitted)."""
        return {
            "schema": "cnlnet2json/1",
            "module": self.module,
            "modules": list(self.modules),
            "includes": list(self.includes),
            "procedures": [p.to_json() for p in self.procedures],
            "nodes": [n.to_json() for n in self.nodes],
            "links": [lk.to_json() for lk in self.links],
            "fsas": [f.to_json() for f in self.fsas],
        }


_Shape = Any
"""A JSON shape: a Python type, ``None`` (null), a tuple of alternatives, a one-element
list (a list of that shape) or a dict of keys (``?key``: optional) to shapes."""

_PROC_INPUT: _Shape = {"name": str, "type": str, "?list": bool}
NETWORK_SHAPE: _Shape = {
    "module": str,
    "?modules": [str],
    "?includes": [str],
    "?procedures": [{"name": str, "?kind": str, "?output": str, "?inputs": [_PROC_INPUT],
                     "?sections": [str]}],
    "nodes": [{"name": str, "proc": str, "?desc": (str, None)}],
    "links": [{"node": str, "input": str,
               "source": {"?node": (str, None), "?const": (str, None)}}],
    "?fsas": [{"node": str, "proc": str, "?desc": (str, None), "society": [str],
               "triggers": [str],
               "states": [{"index": int, "name": str, "?label": str, "?task": str,
                           "behaviour": str, "?triggers": [str]}],
               "?rules": [{"from": str, "to": str, "trigger": str, "trigger_index": int,
                           "priority": int}]}],
}


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string",
            list: "a list", dict: "an object"}.get(type(value), type(value).__name__)


def _want(shape: _Shape) -> str:
    if shape is None:
        return "null"
    if isinstance(shape, tuple):
        return " or ".join(_want(s) for s in shape)
    if isinstance(shape, list):
        return "a list"
    if isinstance(shape, dict):
        return "an object"
    return {bool: "a boolean", int: "a whole number", str: "a string"}[shape]


def shape_error(value: Any, shape: _Shape = NETWORK_SHAPE, where: str = "") -> str | None:
    """The first place where ``value`` does not have ``shape`` (a JSON path and what was
    expected), or ``None``: the ``cnlnet2json/1`` network schema by default."""
    if isinstance(shape, tuple):
        if any(shape_error(value, s, where) is None for s in shape):
            return None
        return f"{where or 'the file'} must be {_want(shape)}, not {_kind(value)}"
    if shape is None:
        ok = value is None
    elif isinstance(shape, list):
        if not isinstance(value, list):
            return f"{where or 'the file'} must be a list, not {_kind(value)}"
        for i, item in enumerate(value):
            err = shape_error(item, shape[0], f"{where}[{i}]")
            if err is not None:
                return err
        return None
    elif isinstance(shape, dict):
        if not isinstance(value, dict):
            return f"{where or 'the file'} must be an object, not {_kind(value)}"
        for key, sub in shape.items():
            optional = key.startswith("?")
            name = key.lstrip("?")
            path = f"{where}.{name}" if where else name
            if name not in value:
                if optional:
                    continue
                return f"{where or 'the file'} has no '{name}'"
            if optional and value[name] is None and sub is not None and not (
                    isinstance(sub, tuple) and None in sub):
                continue  # an optional key given as null: absent
            err = shape_error(value[name], sub, path)
            if err is not None:
                return err
        return None
    elif shape is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    else:
        ok = isinstance(value, shape)
    return None if ok else f"{where or 'the file'} must be {_want(shape)}, not {_kind(value)}"


def network_from_json(data: dict[str, Any], origin: Span = NO_SPAN) -> Network:
    """Load one network in the ``cnlnet2json/1`` schema (e.g. an ``expected/`` file).
    Check it with :func:`shape_error` first: this assumes the shape."""
    nodes = tuple(NetNode(n["name"], n["proc"], n.get("desc")) for n in data["nodes"])
    links = tuple(
        Link(
            lk["node"],
            lk["input"],
            Source(node=lk["source"].get("node"), const=lk["source"].get("const")),
        )
        for lk in data["links"]
    )
    procs = tuple(
        Procedure(
            p["name"],
            p.get("kind", "nprocedure"),
            p.get("output", "Vector"),
            tuple(
                ProcInput(i["name"], i["type"], bool(i.get("list")))
                for i in p.get("inputs", [])
            ),
            tuple(p.get("sections", [])),
        )
        for p in data.get("procedures", [])
    )
    fsas = []
    for f in data.get("fsas", []):
        states = tuple(
            FsaState(
                s["index"], s["name"], s.get("label", ""), s.get("task", ""), s["behaviour"],
                tuple(s.get("triggers", [])),
            )
            for s in f["states"]
        )
        rules = tuple(
            FsaRule(r["from"], r["to"], r["trigger"], r["trigger_index"], r["priority"])
            for r in f.get("rules", [])
        )
        fsas.append(
            Fsa(f["node"], f["proc"], f.get("desc"), tuple(f["society"]), tuple(f["triggers"]),
                states, rules)
        )
    return Network(
        module=data["module"],
        nodes=nodes,
        links=links,
        fsas=tuple(fsas),
        modules=tuple(data.get("modules", [])),
        procedures=procs,
        includes=tuple(data.get("includes", [])),
        origin=origin,
    )


def load_network_json(path: Path) -> Network:
    return network_from_json(json.loads(path.read_text(encoding="utf-8")), Span(str(path)))
