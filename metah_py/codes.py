"""The registry of diagnostic codes.

Codes are stable: tests and users key on them, never on message wording.
Ranges: MH1xx syntax and input, MH2xx names and references, MH3xx times and values,
MH4xx structure (ports, connections, modes, flows), MH5xx analysis and usage,
ML1xx-ML4xx MissionLab translation (``mlab2mh``).
Each code has a one-line title that ``docs/`` lists.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Code:
    code: str
    title: str

    def __str__(self) -> str:
        return self.code


REGISTRY: dict[str, Code] = {}


def _c(code: str, title: str) -> Code:
    if code in REGISTRY:
        raise ValueError(f"duplicate diagnostic code {code}")
    c = Code(code, title)
    REGISTRY[code] = c
    return c


# --- MH1xx: syntax and input ------------------------------------------------------------
SYNTAX = _c("MH101", "syntax error")
ENCODING = _c("MH102", "file is not valid UTF-8 text")
IO_ERROR = _c("MH103", "file cannot be read")
IMPORT_NOT_FOUND = _c("MH104", "imported file not found")
IMPORT_CYCLE = _c("MH105", "import cycle")

# --- MH2xx: names and references --------------------------------------------------------
UNRESOLVED = _c("MH201", "unresolved name")
DUPLICATE = _c("MH202", "duplicate name")
END_MISMATCH = _c("MH203", "'end NAME' does not match the declaration")
UNKNOWN_ATTRIBUTE = _c("MH204", "unknown attribute")
UNKNOWN_ENUM = _c("MH205", "unknown enumeration value")
DUPLICATE_ATTRIBUTE = _c("MH206", "attribute given twice")

# --- MH3xx: times and values ------------------------------------------------------------
MISSING_PERIOD = _c("MH301", "process has no period")
NON_POSITIVE_PERIOD = _c("MH302", "period is not positive")
NEGATIVE_TIME = _c("MH303", "time is negative")
SUB_NS_TIME = _c("MH304", "time is not a whole number of nanoseconds")
BOTH_EXEC_AND_NODES = _c("MH305", "both execution_time and nodes given")
MISSING_EXEC = _c("MH306", "process has neither execution_time nor nodes")
BAD_RANGE = _c("MH307", "execution time range has best > worst")
EXEC_ABOVE_DEADLINE = _c("MH308", "execution time exceeds the deadline")
NON_POSITIVE_DEADLINE = _c("MH309", "deadline is not positive")
MISSING_PRIORITY = _c("MH310", "fixed_priority processor needs a priority on every process")
BAD_VALUE = _c("MH311", "value of the wrong kind for this attribute")
BAD_QUEUE_SIZE = _c("MH312", "queue size must be a positive integer")
OFFSET_TOO_LARGE = _c("MH313", "offset is not smaller than the period")
DUPLICATE_PRIORITY = _c("MH314", "two processes on one processor share a priority")

# --- MH4xx: structure -------------------------------------------------------------------
PORT_DIRECTION = _c("MH401", "connection direction mismatch")
PORT_TYPE = _c("MH402", "connected ports have different types")
TWO_WRITERS = _c("MH403", "two writers to one data in-port")
IMMEDIATE_CYCLE = _c("MH404", "cycle of immediate connections")
UNBOUND_PROCESS = _c("MH405", "process bound to no processor")
PORT_KIND = _c("MH406", "data port connected to an event data port")
UNCONNECTED_IN_PORT = _c("MH407", "in-port is not connected")
NO_INITIAL_MODE = _c("MH408", "modes declared but none is initial")
TWO_INITIAL_MODES = _c("MH409", "more than one initial mode")
NOT_IN_APPLICATION = _c("MH410", "process is not part of the application")
FLOW_BROKEN = _c("MH411", "flow step is not a connection")
QUEUE_ON_DATA_PORT = _c("MH412", "queue settings on a data port")
NO_APPLICATION = _c("MH413", "model has no application")
SELF_CONNECTION = _c("MH414", "process connected to itself")
PROCESS_TWO_PROCESSORS = _c("MH415", "process bound to two processors")
SAMPLED_CONNECTION = _c("MH416", "sampled connection is non-deterministic")
NODE_NOT_IN_MODE_PROCESS = _c("MH417", "mode names a node no active process contains")

# --- MH5xx: analysis and usage ----------------------------------------------------------
USAGE = _c("MH501", "command-line usage error")
INFEASIBLE = _c("MH502", "processor schedule is infeasible")
UNKNOWN_MODE = _c("MH503", "no such mode")
