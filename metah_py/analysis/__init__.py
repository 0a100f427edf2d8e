"""Exact schedulability analysis on a neutral task model (see ``docs/analysis-core.md``).

The wiring layer builds one :class:`TaskSet` per processor and mode and calls the pure
functions re-exported here; every result is frozen, typed data.

Names are imported on first use (PEP 562): importing one submodule (the validator needs
the task model) must not pay for numpy and every analysis.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from metah_py.analysis.audsley import PriorityAssignment, audsley
    from metah_py.analysis.breakdown import Breakdown, breakdown, edf_breakdown, fp_breakdown
    from metah_py.analysis.edf import (
        DemandViolation,
        EdfResult,
        EdfStatus,
        edf_demand_test,
        edf_feasible,
    )
    from metah_py.analysis.explain import Advice, Explanation, Miss, WcetCut, explain
    from metah_py.analysis.rta import (
        Interference,
        ResponseStatus,
        ResponseTime,
        RtaResult,
        fp_schedulable,
        response_times,
    )
    from metah_py.analysis.scaling import LimitStatus
    from metah_py.analysis.sensitivity import (
        Sensitivity,
        edf_sensitivity,
        fp_sensitivity,
        sensitivity,
    )
    from metah_py.analysis.simulate import (
        EventKind,
        JobRecord,
        SimEvent,
        SimulationResult,
        Slice,
        TaskStats,
        default_horizon,
        simulate,
    )
    from metah_py.analysis.taskset import Policy, Task, TaskSet, hyperperiod, priority_order
    from metah_py.analysis.utilization import UtilizationInfo, total_utilization, utilization_info

_MODULE = {
    "Advice": "metah_py.analysis.explain",
    "Breakdown": "metah_py.analysis.breakdown",
    "DemandViolation": "metah_py.analysis.edf",
    "EdfResult": "metah_py.analysis.edf",
    "EdfStatus": "metah_py.analysis.edf",
    "EventKind": "metah_py.analysis.simulate",
    "Explanation": "metah_py.analysis.explain",
    "Interference": "metah_py.analysis.rta",
    "JobRecord": "metah_py.analysis.simulate",
    "LimitStatus": "metah_py.analysis.scaling",
    "Miss": "metah_py.analysis.explain",
    "Policy": "metah_py.analysis.taskset",
    "PriorityAssignment": "metah_py.analysis.audsley",
    "ResponseStatus": "metah_py.analysis.rta",
    "ResponseTime": "metah_py.analysis.rta",
    "RtaResult": "metah_py.analysis.rta",
    "Sensitivity": "metah_py.analysis.sensitivity",
    "SimEvent": "metah_py.analysis.simulate",
    "SimulationResult": "metah_py.analysis.simulate",
    "Slice": "metah_py.analysis.simulate",
    "Task": "metah_py.analysis.taskset",
    "TaskSet": "metah_py.analysis.taskset",
    "TaskStats": "metah_py.analysis.simulate",
    "UtilizationInfo": "metah_py.analysis.utilization",
    "WcetCut": "metah_py.analysis.explain",
    "audsley": "metah_py.analysis.audsley",
    "breakdown": "metah_py.analysis.breakdown",
    "default_horizon": "metah_py.analysis.simulate",
    "edf_breakdown": "metah_py.analysis.breakdown",
    "edf_demand_test": "metah_py.analysis.edf",
    "edf_feasible": "metah_py.analysis.edf",
    "edf_sensitivity": "metah_py.analysis.sensitivity",
    "explain": "metah_py.analysis.explain",
    "fp_breakdown": "metah_py.analysis.breakdown",
    "fp_schedulable": "metah_py.analysis.rta",
    "fp_sensitivity": "metah_py.analysis.sensitivity",
    "hyperperiod": "metah_py.analysis.taskset",
    "priority_order": "metah_py.analysis.taskset",
    "response_times": "metah_py.analysis.rta",
    "sensitivity": "metah_py.analysis.sensitivity",
    "simulate": "metah_py.analysis.simulate",
    "total_utilization": "metah_py.analysis.utilization",
    "utilization_info": "metah_py.analysis.utilization",
}


def __getattr__(name: str) -> Any:
    module = _MODULE.get(name)
    if module is None:
        raise AttributeError(f"module 'metah_py.analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


class _Package(types.ModuleType):
    """Five functions share their name with their submodule (``audsley``, ``breakdown``,
    ``explain``, ``sensitivity``, ``simulate``). Importing a submodule makes Python bind
    it on the package; the package attribute stays the function, as it was when the
    package imported everything eagerly."""

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and name in _MODULE:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__all__ = [
    "Advice",
    "Breakdown",
    "DemandViolation",
    "EdfResult",
    "EdfStatus",
    "EventKind",
    "Explanation",
    "Interference",
    "JobRecord",
    "LimitStatus",
    "Miss",
    "Policy",
    "PriorityAssignment",
    "ResponseStatus",
    "ResponseTime",
    "RtaResult",
    "Sensitivity",
    "SimEvent",
    "SimulationResult",
    "Slice",
    "Task",
    "TaskSet",
    "TaskStats",
    "UtilizationInfo",
    "WcetCut",
    "audsley",
    "breakdown",
    "default_horizon",
    "edf_breakdown",
    "edf_demand_test",
    "edf_feasible",
    "edf_sensitivity",
    "explain",
    "fp_breakdown",
    "fp_schedulable",
    "fp_sensitivity",
    "hyperperiod",
    "priority_order",
    "response_times",
    "sensitivity",
    "simulate",
    "total_utilization",
    "utilization_info",
]
