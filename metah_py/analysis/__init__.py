"""Exact schedulability analysis on a neutral task model (see ``docs/analysis-core.md``).

The wiring layer builds one :class:`TaskSet` per processor and mode and calls the pure
functions re-exported here; every result is frozen, typed data.
"""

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
