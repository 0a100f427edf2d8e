"""The runtime: executes a model with the analysis' semantics and measures it.

Public API (``docs/runtime.md``): :class:`NodeContext` (what node functions get),
:func:`run` with :class:`RunOptions` -> :class:`RunResult`, :func:`load_application`
(model -> generated runtime, in memory), :func:`current_call` (for device
implementations), :func:`current_run` (the run in progress, host side), :func:`measure_overhead` (a
per-job ``dispatch_overhead`` measured on this machine).
"""

from metah_py.runtime.api import (
    Progress,
    RunError,
    RunHandle,
    RunOptions,
    RunResult,
    current_run,
    measure_overhead,
    run,
)
from metah_py.runtime.context import NodeContext
from metah_py.runtime.devices import DeviceCall, DeviceError, current_call
from metah_py.runtime.generated import load_application
from metah_py.runtime.spec import ApplicationSpec

__all__ = [
    "ApplicationSpec",
    "DeviceCall",
    "DeviceError",
    "NodeContext",
    "Progress",
    "RunError",
    "RunHandle",
    "RunOptions",
    "RunResult",
    "current_call",
    "current_run",
    "load_application",
    "measure_overhead",
    "run",
]
