"""One table of scheduling policies: :data:`SCHEDULERS` maps every
:class:`~metah_py.model.policy.Policy` to the :class:`Scheduler` that analyses it.

Every policy-dependent question (verdict, responses, scaling, sensitivity, explanation,
limited preemption, simulation dispatch order) goes through this table; nothing else in
the analyses branches on the policy. Adding a policy is one module here plus one row (see
``docs/analysis-core.md``, "Adding a policy"); ``tests/analysis/test_schedulers.py``
checks every row against the exact simulator.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from metah_py.analysis.schedulers.base import Dispatch, LimitedOutcome, Response, Scheduler
from metah_py.analysis.schedulers.edf import Edf
from metah_py.analysis.schedulers.fixed_priority import FixedPriority
from metah_py.model.policy import Policy

__all__ = ["SCHEDULERS", "Dispatch", "LimitedOutcome", "Response", "Scheduler", "scheduler"]

SCHEDULERS: Mapping[Policy, Scheduler] = MappingProxyType({
    Policy.RATE_MONOTONIC: FixedPriority(Policy.RATE_MONOTONIC),
    Policy.DEADLINE_MONOTONIC: FixedPriority(Policy.DEADLINE_MONOTONIC),
    Policy.FIXED_PRIORITY: FixedPriority(Policy.FIXED_PRIORITY),
    Policy.EDF: Edf(),
})


def scheduler(policy: Policy) -> Scheduler:
    """The scheduler of ``policy`` (``KeyError`` names a policy without a row)."""
    return SCHEDULERS[policy]
