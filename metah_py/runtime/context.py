"""The node context: what a node function sees (TEAM.md, "Interface contract").

A node (or a process declared with ``execution_time``) is a plain synchronous function
``fn(ctx) -> None``, called once per job in node declaration order. The runtime owns all
timing; the context only carries values. Members named in the contract are stable; the
others are additions.
"""

from __future__ import annotations

from collections.abc import Mapping
from contextlib import AbstractContextManager
from types import MappingProxyType
from typing import Any, Protocol

__all__ = ["JobFrame", "NodeContext"]

_EMPTY: Mapping[str, Any] = MappingProxyType({})


class _Host(Protocol):
    """What the executive provides to a context (internal)."""

    def device(self, name: str, ctx: NodeContext) -> object: ...

    def request_mode(self, name: str, ctx: NodeContext) -> object: ...

    def lock(self, name: str, ctx: NodeContext) -> AbstractContextManager[None]: ...


class JobFrame:
    """The per-job part of the context, shared by the nodes of one job."""

    __slots__ = ("deadline_ns", "events", "fresh", "input_jobs", "inputs", "job", "local",
                 "mode", "outputs", "release_ns", "stale")

    def __init__(self, job: int, release_ns: int, deadline_ns: int, mode: str,
                 inputs: Mapping[str, object], fresh: Mapping[str, bool],
                 stale: Mapping[str, bool], input_jobs: Mapping[str, int | None]) -> None:
        self.job = job
        self.release_ns = release_ns
        self.deadline_ns = deadline_ns
        self.mode = mode
        self.inputs = inputs
        self.fresh = fresh
        self.stale = stale
        self.input_jobs = input_jobs
        self.outputs: dict[str, object] = {}
        self.local: dict[str, object] = {}
        self.events: dict[str, list[object]] = {}


class NodeContext:
    """The context passed to a node function.

    Contract members: ``now_ns`` (release time of this job, ns since the run's epoch),
    ``job`` (0-based index on the release grid: release = offset + job * period),
    ``process``, ``node``, ``mode``, ``inputs`` (frozen at dispatch: data port -> value
    chosen by the connection's timing, ``None`` before any; event data port -> tuple of
    the events delivered to this job, oldest first), ``fresh`` (data port -> new value
    since this process's previous job), ``outputs`` (assign a data out port to publish
    it), ``emit(port, value)`` (queue an event), ``local`` (values handed between the
    nodes of one job, keyed by the producing node's name), ``state`` (this node's private
    state across jobs), ``config`` (static per-node configuration), ``request_mode(name)``,
    ``device(name)``.

    Additions: ``stale`` (data port -> the value that should be visible has not arrived:
    its producer missed its deadline; the value given is the newest older one, flagged),
    ``input_jobs`` (data port -> index of the producer job whose value this is, ``None``
    before any), ``deadline_ns`` (absolute deadline of this job), ``budget_ns`` (this
    node's declared worst-case execution time).
    """

    __slots__ = ("_cpu0", "_frame", "_host", "_remote_ns", "budget_ns", "config", "node",
                 "process", "state")

    def __init__(self, process: str, node: str, budget_ns: int, host: _Host,
                 config: Mapping[str, object] | None = None) -> None:
        self.process = process
        self.node = node
        self.budget_ns = budget_ns
        self.config: Mapping[str, object] = (MappingProxyType(dict(config)) if config
                                              else _EMPTY)
        self.state: dict[str, object] = {}
        self._host = host
        self._frame: JobFrame | None = None
        self._cpu0 = 0
        self._remote_ns = 0

    def _f(self) -> JobFrame:
        f = self._frame
        if f is None:
            raise RuntimeError("this node context is used outside its job")
        return f

    @property
    def now_ns(self) -> int:
        return self._f().release_ns

    @property
    def job(self) -> int:
        return self._f().job

    @property
    def deadline_ns(self) -> int:
        return self._f().deadline_ns

    @property
    def mode(self) -> str:
        return self._f().mode

    @property
    def inputs(self) -> Mapping[str, object]:
        return self._f().inputs

    @property
    def fresh(self) -> Mapping[str, bool]:
        return self._f().fresh

    @property
    def stale(self) -> Mapping[str, bool]:
        return self._f().stale

    @property
    def input_jobs(self) -> Mapping[str, int | None]:
        return self._f().input_jobs

    @property
    def outputs(self) -> dict[str, object]:
        return self._f().outputs

    @property
    def local(self) -> dict[str, object]:
        return self._f().local

    def emit(self, port: str, value: object) -> None:
        """Queue an event on the event data out port ``port``."""
        self._f().events.setdefault(port, []).append(value)

    def request_mode(self, name: str) -> None:
        """Ask for a change to mode ``name`` from the mode this job runs in; its request
        instant is this job's deadline (``docs/runtime.md``, "Modes": with declared
        transitions the analysed protocol, new processes at that instant + the analysed
        offset; without, the first hyperperiod boundary of the old and new modes at or
        after it). A request from a mode that is no longer the last scheduled one is
        dropped; one that is no declared transition is refused."""
        self._host.request_mode(name, self)

    def device(self, name: str) -> object:
        """The device called ``name`` (``KeyError`` naming it if the host has none)."""
        return self._host.device(name, self)

    def lock(self, name: str) -> AbstractContextManager[None]:
        """Hold the shared data object ``name`` (``shared data``) for a ``with`` block:
        the node runs at the object's ceiling until the block ends (immediate ceiling,
        ``docs/runtime.md``); released at the end of the node at the latest. ``KeyError``
        if the process is not among the object's declared users."""
        return self._host.lock(name, self)

    def __repr__(self) -> str:
        f = self._frame
        where = f"job {f.job}" if f is not None else "idle"
        return f"<NodeContext {self.process}.{self.node} {where}>"
