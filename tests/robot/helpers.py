"""A minimal node context for calling node functions directly."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from metah_py.sim.lockstep import VirtualContext


def link(name: str, source: object) -> list[object]:
    """A config link: a node source (``"@node"``) or a constant (text)."""
    if isinstance(source, str) and source.startswith("@"):
        return [name, {"node": source[1:]}]
    return [name, {"const": str(source)}]


def ctx(node: str = "n", *, config: Mapping[str, Any] | None = None,
        local: dict[str, object] | None = None, inputs: dict[str, object] | None = None,
        devices: dict[str, object] | None = None, now_ns: int = 0, job: int = 0,
        mode: str | None = None, state: dict[str, object] | None = None,
        requests: list[str] | None = None) -> VirtualContext:
    return VirtualContext(now_ns=now_ns, job=job, process="p", node=node, mode=mode,
                          inputs=inputs or {}, fresh={}, outputs={}, local=local or {},
                          state=state if state is not None else {}, config=config or {},
                          devices=devices or {}, requests=requests if requests is not None
                          else [])


def call(fn: Callable[[Any], None], *links: list[object], node: str = "n",
         **kw: Any) -> object:
    """Run ``fn`` once with the given links; its published output."""
    cfg = dict(kw.pop("config", {}) or {})
    cfg.setdefault("inputs", list(links))
    c = ctx(node, config=cfg, **kw)
    fn(c)
    return c.local.get(node)
