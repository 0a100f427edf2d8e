"""The domain model: frozen dataclasses that every analysis, translator and generator uses.

The model is produced by :mod:`metah_py.lang` (from ``.mh`` text) or built directly (by
the MissionLab translator). It holds *names* for references; :mod:`metah_py.validate`
checks that they resolve, and analyses run only on a model without errors.
Times are integers in nanoseconds. Spans are excluded from equality, so a model that
was printed and parsed again compares equal to the original.
"""

from metah_py.model.policy import Policy, Scheduling
from metah_py.model.synth import (
    Attr,
    BinOp,
    Choice,
    Constant,
    Constraint,
    Expr,
    Harmonic,
    Name,
    Neg,
    Num,
    Option,
    Parameter,
    PeriodDomain,
    Pow,
)
from metah_py.model.system import (
    Application,
    Binding,
    Bus,
    BusPolicy,
    Connection,
    ExecTime,
    Flow,
    FlowStep,
    MissPolicy,
    Mode,
    Node,
    Overflow,
    OverrunPolicy,
    Port,
    PortDirection,
    PortKind,
    Process,
    Processor,
    System,
    Timing,
    TypeDef,
)

__all__ = [
    "Application",
    "Attr",
    "BinOp",
    "Binding",
    "Bus",
    "BusPolicy",
    "Choice",
    "Connection",
    "Constant",
    "Constraint",
    "ExecTime",
    "Expr",
    "Flow",
    "FlowStep",
    "Harmonic",
    "MissPolicy",
    "Mode",
    "Name",
    "Neg",
    "Node",
    "Num",
    "Option",
    "Overflow",
    "OverrunPolicy",
    "Parameter",
    "PeriodDomain",
    "Policy",
    "Port",
    "PortDirection",
    "PortKind",
    "Pow",
    "Process",
    "Processor",
    "Scheduling",
    "System",
    "Timing",
    "TypeDef",
]
