"""How a MissionLab primitive becomes a node function of the runtime (``fn(ctx)``).

The runtime calls every node once per job as ``fn(ctx)`` (TEAM.md, node implementation
contract). A primitive is written as a pure ``compute(args, run) -> value`` and wrapped
by :func:`primitive`, which

- reads the node's CNL links from ``ctx.config`` (written by ``mlab2mh translate``):
  ``{"procedure": "MOVE_TO", "inputs": [[input, {"node": id} | {"const": "{..}"}], ...],
  "port": id | None, "seed": int}``; list inputs (COOP's ``members``/``weight``)
  repeat, in order;
- resolves a node source from ``ctx.local`` (a producer in the same process, already run
  in this job because nodes are ordered producers first) or from ``ctx.inputs`` (a
  producer in another process, through the in-port named after it), ``None`` when the
  producer has not produced yet or is not active in this mode;
- parses constants once (cached in ``ctx.state``);
- keeps per-activation state: MissionLab re-initialises a node that becomes active again
  (a sub-FSA restarts at Start, a WAIT timer restarts). A node whose job sequence has a
  gap while the mode changed was inactive in between, and starts afresh;
- publishes the output to ``ctx.local[ctx.node]`` and, when another process consumes it,
  to ``ctx.outputs[port]``.

A procedure without an implementation never silently does nothing: the translator
reports it (ML601), and :func:`missing` is a node function that raises naming it.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from metah_py.behaviors.values import Const, ConstError, parse_const


class Ctx(Protocol):
    """The members of the runtime's ``NodeContext`` that behaviours use."""

    now_ns: int
    job: int
    process: str
    node: str
    mode: str | None
    inputs: Mapping[str, object]
    outputs: dict[str, object]
    local: dict[str, object]
    state: dict[str, object]
    config: Mapping[str, object]

    def request_mode(self, name: str) -> None: ...

    def device(self, name: str) -> object: ...


class BehaviorError(RuntimeError):
    """A node cannot do its job (missing device, bad configuration)."""


@dataclass(frozen=True, slots=True)
class Primitive:
    """One implemented MissionLab procedure."""

    name: str
    inputs: tuple[str, ...]
    output: str  # CNL output type; "void" for actuators
    lists: tuple[str, ...]  # list inputs
    doc: str
    function: Callable[[Ctx], None] = field(compare=False)
    device: bool = False  # needs the robot device

    @property
    def implementation(self) -> str:
        """The ``implementation => "module:function"`` string of this primitive."""
        return f"{self.function.__module__}:{self.function.__name__}"


REGISTRY: dict[str, Primitive] = {}


class Args:
    """A node's input values for one job: ``a["v"]`` (the first link of an input, or
    ``None`` when unconnected), ``a.all("members")`` (every link of a list input)."""

    __slots__ = ("_values",)

    def __init__(self, values: dict[str, list[object]]) -> None:
        self._values = values

    def __getitem__(self, name: str) -> object:
        v = self._values.get(name)
        return v[0] if v else None

    def get(self, name: str, default: object = None) -> object:
        v = self._values.get(name)
        return v[0] if v else default

    def all(self, name: str) -> list[object]:
        return list(self._values.get(name, ()))

    def __contains__(self, name: str) -> bool:
        return name in self._values


class Run:
    """What a primitive sees of its context: time, per-activation state, the robot."""

    __slots__ = ("ctx", "state")

    def __init__(self, ctx: Ctx, state: dict[str, Any]) -> None:
        self.ctx = ctx
        self.state = state

    @property
    def now_ns(self) -> int:
        return self.ctx.now_ns

    @property
    def node(self) -> str:
        return self.ctx.node

    @property
    def seed(self) -> int:
        """A per-node seed: the run's seed mixed with the node's name (stable)."""
        base = self.ctx.config.get("seed", 0)
        return (int(base) if isinstance(base, int) else 0) * 1_000_003 + zlib.crc32(
            self.ctx.node.encode())

    def robot(self) -> Any:
        """The simulator's robot device (``ctx.device("robot")``)."""
        try:
            return self.ctx.device("robot")
        except KeyError:
            proc = self.ctx.config.get("procedure", "?")
            raise BehaviorError(
                f"node {self.ctx.node} ({proc}) needs the robot device: run the model with "
                "a world (metah run MODEL.mh --world FILE.ovl)") from None

    def robot_or_none(self) -> Any:
        try:
            return self.ctx.device("robot")
        except KeyError:
            return None


_Source = tuple[str, str | None, Const | None]  # (input, producer node, constant)


def _links(ctx: Ctx) -> list[_Source]:
    """The node's links from its configuration, constants parsed (cached per node)."""
    cached = ctx.state.get("__links")
    if cached is not None:
        return cached  # type: ignore[return-value]
    out: list[_Source] = []
    raw = ctx.config.get("inputs", [])
    if not isinstance(raw, list | tuple):
        raise BehaviorError(f"node {ctx.node}: configuration 'inputs' must be a list")
    for item in raw:
        if not (isinstance(item, list | tuple) and len(item) == 2 and isinstance(item[1], dict)):
            raise BehaviorError(f"node {ctx.node}: bad link {item!r} in its configuration")
        name, src = str(item[0]), item[1]
        if "node" in src:
            out.append((name, str(src["node"]), None))
        else:
            try:
                out.append((name, None, parse_const(str(src.get("const", "")))))
            except ConstError as exc:
                raise BehaviorError(f"node {ctx.node}, input {name}: {exc}") from None
    ctx.state["__links"] = out
    return out


def resolve(ctx: Ctx) -> Args:
    """The node's input values for this job."""
    values: dict[str, list[object]] = {}
    local, inputs = ctx.local, ctx.inputs
    for name, src, const in _links(ctx):
        if src is None:
            v: object = const
        elif src in local:
            v = local[src]
        else:
            v = inputs.get(src)
        values.setdefault(name, []).append(v)
    return Args(values)


def activation_state(ctx: Ctx) -> dict[str, Any]:
    """The node's per-activation state (fresh after the node was inactive)."""
    st = ctx.state
    last = st.get("__job")
    mode = ctx.mode
    fresh = last is None or (ctx.job != last + 1 and st.get("__mode") != mode)  # type: ignore[operator]
    st["__job"] = ctx.job
    st["__mode"] = mode
    if fresh or "__act" not in st:
        st["__act"] = {}
    act = st["__act"]
    assert isinstance(act, dict)
    return act


def publish(ctx: Ctx, value: object) -> None:
    ctx.local[ctx.node] = value
    port = ctx.config.get("port")
    if isinstance(port, str) and port:
        ctx.outputs[port] = value


Compute = Callable[[Args, Run], object]


def primitive(name: str, inputs: tuple[str, ...], output: str, doc: str,
              lists: tuple[str, ...] = (), device: bool = False,
              ) -> Callable[[Compute], Callable[[Ctx], None]]:
    """Register ``compute`` as the implementation of MissionLab procedure ``name``; the
    decorated name becomes the node function ``fn(ctx)``."""

    def wrap(compute: Compute) -> Callable[[Ctx], None]:
        def node(ctx: Ctx) -> None:
            act = activation_state(ctx)
            value = compute(resolve(ctx), Run(ctx, act))
            if output != "void":
                publish(ctx, value)

        node.__name__ = compute.__name__
        node.__qualname__ = compute.__qualname__
        node.__module__ = compute.__module__
        node.__doc__ = compute.__doc__ or doc
        node.compute = compute  # type: ignore[attr-defined]
        if name in REGISTRY:
            raise ValueError(f"procedure {name} implemented twice")
        REGISTRY[name] = Primitive(name, inputs, output, lists, doc, node, device)
        return node

    return wrap


def missing(ctx: Ctx) -> None:
    """Stand-in for a procedure the library lacks: fails loudly, naming it."""
    proc = ctx.config.get("procedure", "?")
    raise BehaviorError(f"node {ctx.node}: MissionLab procedure {proc} has no implementation "
                        "in metah_py.behaviors (see docs/robot.md, coverage)")
