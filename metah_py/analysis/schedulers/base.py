"""The :class:`Scheduler` protocol: what one scheduling policy provides to the analyses.

A scheduler answers, for one :class:`~metah_py.analysis.taskset.TaskSet` under its
policy, the questions the system analysis, the explanations and the simulator ask. It is
stateless; the table :data:`metah_py.analysis.schedulers.SCHEDULERS` holds one per
:class:`~metah_py.model.policy.Policy`. Each method returns the frozen result types of the
analysis modules (``rta``, ``edf``, ``edf_response``, ``breakdown``, ``sensitivity``,
``explain``, ``limited``); the schedulers only choose and combine them.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from metah_py.analysis.blocking import NONE as NO_BLOCKING
from metah_py.analysis.blocking import Blocking
from metah_py.analysis.breakdown import Breakdown
from metah_py.analysis.edf_response import EdfResponse
from metah_py.analysis.explain import Explanation
from metah_py.analysis.limited import Chunks, LimitedEdfResult, LimitedFpResult
from metah_py.analysis.report import ResponseKind
from metah_py.analysis.rta import ResponseTime
from metah_py.analysis.sensitivity import MAX_EVALUATIONS, Sensitivity
from metah_py.analysis.taskset import TaskSet
from metah_py.model.policy import Policy

__all__ = ["Dispatch", "LimitedOutcome", "Response", "Scheduler"]


class Dispatch(enum.Enum):
    """Which ready job a uniprocessor runs (the simulator's ready-queue key)."""

    PRIORITY = "priority"
    """The job of the highest-priority task (``TaskSet.order``); one task's jobs in
    release order."""
    DEADLINE = "deadline"
    """The job with the earliest absolute deadline; ties by ``TaskSet.order``, then the
    earlier job."""


@dataclass(frozen=True, slots=True)
class Response:
    """One task's worst-case response as the system report shows it."""

    response_ns: int | None
    rank: int | None
    """1-based fixed-priority rank (``None`` without fixed priorities)."""
    detail: ResponseTime | EdfResponse
    """The analysis' own explanation of the number (busy window, interference)."""
    kind: ResponseKind
    blocking: Blocking = NO_BLOCKING
    """The blocking term included in :attr:`response_ns` and its cause."""


@dataclass(frozen=True, slots=True)
class LimitedOutcome:
    """The verdict with preemption between chunks (nodes) only."""

    result: LimitedFpResult | LimitedEdfResult
    feasible: bool
    responses: dict[str, tuple[int | None, ResponseKind]]
    """Per task: the response bound (``None``: none proved) and what it is."""
    blocking_ns: dict[str, int]
    """Per task: the blocking by lower-priority (later-deadline) regions or critical
    sections."""
    blockers: dict[str, Blocking] | None = None
    """Per task: the cause of that blocking (``None``: not known)."""


@runtime_checkable
class Scheduler(Protocol):
    """One scheduling policy of one processor (see ``docs/analysis-core.md``, "Adding a
    policy")."""

    @property
    def policy(self) -> Policy:
        """The table key."""
        ...

    @property
    def dispatch(self) -> Dispatch:
        """The dispatch rule the simulator applies."""
        ...

    def feasible(self, ts: TaskSet) -> bool:
        """Exact verdict (fully preemptive), as fast as possible."""
        ...

    def explain(self, ts: TaskSet, *, advice: bool = True, cuts: bool = True,
                scaling: Breakdown | None = None,
                sensitivities: tuple[Sensitivity, ...] | None = None) -> Explanation:
        """Exact verdict with its explanation (and advice when infeasible): see
        :func:`metah_py.analysis.explain.explain`."""
        ...

    def responses(self, ts: TaskSet, why: Explanation) -> dict[str, Response]:
        """Worst-case response of every task (declaration order), ``why`` being
        :meth:`explain` of the same set."""
        ...

    def breakdown(self, ts: TaskSet) -> Breakdown:
        """Exact critical scaling factor of the wcets."""
        ...

    def sensitivity(self, ts: TaskSet, tasks: Sequence[str] | None = None, *,
                    max_evaluations: int | None = MAX_EVALUATIONS,
                    on_task: Callable[[int, int], None] | None = None
                    ) -> tuple[Sensitivity, ...]:
        """Largest wcet of each task (others unchanged) keeping the set feasible."""
        ...

    def limited(self, ts: TaskSet, chunks: Chunks) -> LimitedOutcome:
        """Verdict and responses with preemption only between the chunks of each job."""
        ...

    def limited_breakdown(self, ts: TaskSet, chunks: Chunks) -> Breakdown:
        """Verified lower bound of the scaling factor with preemption between chunks."""
        ...
