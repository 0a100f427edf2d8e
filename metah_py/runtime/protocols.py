"""Shared data locking and non-preemptive code in the runtime, at node granularity, with
the analysis' semantics (``docs/runtime.md``, "Shared data and non-preemptive code").

* **Immediate ceiling** (``protocol => immediate_ceiling`` or ``priority_ceiling``; both
  are analysed with the same worst-case blocking): a node holding a shared object runs at
  the object's ceiling, the priority of its highest-priority user on the processor. A
  node takes an object with ``with ctx.lock("pose"): ...``; the object is released at the
  end of the block, and at the latest at the end of the node (a critical section lies
  within one node, as the analysis assumes). Synthetic runs (``--synthetic``) hold each
  object of an accessing process for its declared critical section at the start of the
  first active node long enough for all of them (:func:`synthetic_sections`).
* **Non-preemptive** (``preemptible => false``): a process's started job is not preempted
  at node boundaries; a node runs to its end once started.

With ``--isolation none`` a node is never preempted anyway, so a critical section inside
a node is already protected and a non-preemptive node already atomic; the executive keeps
a started non-preemptive job on the processor until it ends
(:func:`keeps_processor`). With ``--isolation process`` (fixed priority) the kernel
preempts anywhere, so the group's ``SCHED_FIFO`` priority is raised while it runs
non-preemptive code or holds an object (:func:`running_rank`): rank 0 (the top priority of
the processor; equal priority does not preempt under ``SCHED_FIFO``) for non-preemptive
code, the ceiling for a held object (the holder keeps the processor against its equal,
the ceiling's own user, as the immediate ceiling protocol has it).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from metah_py.runtime.spec import LockSpec, ProcessSpec

__all__ = ["keeps_processor", "running_rank", "synthetic_sections"]


def running_rank(spec: ProcessSpec, node: int | None, held: Iterable[str] = ()) -> int:
    """The rank (0 = highest) a job of ``spec`` runs at while in node ``node`` (``None``:
    between nodes) holding the objects ``held``: its own rank, the top of the processor
    for non-preemptive code, or the highest ceiling of what it holds."""
    if not spec.preemptible or (node is not None and not spec.nodes[node].preemptible):
        return 0
    rank = spec.rank
    names = set(held)
    for lk in spec.locks:
        if lk.name in names:
            rank = min(rank, lk.ceiling_rank)
    return rank


def keeps_processor(spec: ProcessSpec, started: bool) -> bool:
    """Whether a job of ``spec`` that has run ``started`` nodes and is not over keeps the
    processor at the next node boundary (``--isolation none``): a non-preemptive
    process's started job does."""
    return started and not spec.preemptible


def synthetic_sections(spec: ProcessSpec, active: Sequence[int]
                       ) -> tuple[int | None, tuple[LockSpec, ...]]:
    """Where a synthetic job of ``spec`` holds its shared objects: ``(node, locks)``, the
    first active node whose worst-case time covers every declared critical section one
    after the other (each object held for its section from the node's start), or
    ``(None, ())`` when no node is long enough (then it holds nothing: less blocking than
    analysed, never more)."""
    if not spec.locks:
        return None, ()
    need = sum(lk.critical_ns for lk in spec.locks)
    for n in active:
        if spec.nodes[n].worst_ns >= need:
            return n, spec.locks
    return None, ()
