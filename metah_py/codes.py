"""The registry of diagnostic codes.

Codes are stable: tests and users key on them, never on message wording.
Ranges: MH1xx syntax and input, MH2xx names and references, MH3xx times and values,
MH4xx structure (ports, connections, modes, flows), MH5xx analysis, usage and running,
MH6xx synthesis, ML1xx-ML4xx MissionLab translation (``mlab2mh``), ML5xx worlds and the
robot simulator, ML6xx the behaviour library. Each code has a one-line title, and
``docs/codes.md`` documents every code (``tests/docs/test_docs.py`` checks it).
:meth:`metah_py.diagnostics.Diagnostics.error` takes a :class:`Code`, so a diagnostic
cannot carry a code that is not registered here.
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
RESERVED_NAME = _c("MH207", "reserved word used as a name")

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
PRIORITY_IGNORED = _c("MH320", "priority ignored by the processor's scheduling policy")
ZERO_EXECUTION_TIME = _c("MH321", "process has a worst-case execution time of zero")

# --- MH34x: shared data, locking protocols, non-preemptive code -------------------------
SHARED_NO_ACCESS = _c("MH340", "shared data lists no accesses")
PRIORITY_INVERSION = _c("MH341", "data shared on a processor with protocol => none "
                                 "(unbounded priority inversion)")
SHARED_ACROSS_PROCESSORS = _c("MH342", "shared data accessed from two processors")
CRITICAL_ABOVE_EXEC = _c("MH343", "critical section longer than the process's execution time")
SHARED_TWICE = _c("MH344", "process listed twice in one shared data's accesses")

# --- MH36x: runtime attributes (implementation, fault policies) ------------------------
BAD_IMPLEMENTATION = _c("MH360", "implementation is not an importable 'package.module:function'")
IMPLEMENTATION_WITH_NODES = _c("MH361", "implementation on a process that has nodes")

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
NO_APPLICATION = _c("MH413", "model has no application to analyse, simulate or draw")
PROCESS_TWO_PROCESSORS = _c("MH415", "process bound to two processors")
SAMPLED_CONNECTION = _c("MH416", "sampled connection is non-deterministic")
NODE_NOT_IN_MODE_PROCESS = _c("MH417", "mode names a node no active process contains")
IMMEDIATE_RATES = _c("MH418", "immediate connection between different processors or periods")
IMMEDIATE_PRECEDENCE = _c("MH419", "immediate connection against the processor's priorities")
EMPTY_MODE = _c("MH420", "mode lists nothing, so every process is active in it")
QUEUE_ON_OUT_PORT = _c("MH421", "queue_size on an out port is ignored")
DUPLICATE_CONNECTION = _c("MH422", "connection given twice")
TRANSITION_UNKNOWN_MODE = _c("MH423", "mode transition names an unknown mode")
TRANSITION_UNKNOWN_PORT = _c("MH424", "mode transition event is not an out port or node")
TRANSITION_TO_ITSELF = _c("MH425", "mode transition from a mode to itself")
DUPLICATE_TRANSITION = _c("MH426", "mode transition given twice")
UNREACHABLE_MODE = _c("MH427", "mode unreachable from the initial mode")
TRANSITION_EVENT_INACTIVE = _c("MH428", "mode transition event's process is not active "
                                        "in the source mode")

# --- MH43x: buses and distribution (docs/distribution.md) -------------------------------
BUS_NO_SIZE = _c("MH430", "connection over a bus has no message size on its source port")
BUS_BANDWIDTH = _c("MH431", "bus has no positive bandwidth")
BUS_SAME_PROCESSOR = _c("MH432", "bus on a connection within one processor is ignored")
BUS_ATTRIBUTE_ON_LOCAL = _c("MH433", "message size or frame priority without a bus")
APART_TOO_FEW = _c("MH440", "apart lists fewer than two distinct processes")
APART_SHARED = _c("MH441", "processes that must be apart are bound to the same processor")
RELEASED_BY_PORT = _c("MH434", "released_by names no in port of the process")
RELEASED_BY_SOURCE = _c("MH435", "released_by port is not fed by exactly one connection")
RELEASED_BY_PERIOD = _c("MH436", "event-triggered process's period differs from its trigger's")
RELEASED_BY_TIMING = _c("MH437", "connection of an event-triggered process is not sampled")
RELEASED_BY_OWN_RELEASE = _c("MH438", "event-triggered process declares an offset or jitter")
RELEASED_BY_NO_HEAD = _c("MH439", "released_by chain has no time-triggered process at its head")

# --- MH5xx: analysis and usage ----------------------------------------------------------
USAGE = _c("MH501", "command-line usage error")
UNKNOWN_MODE = _c("MH503", "no such mode")

# --- MH56x: running a model (metah run, metah gen runtime) ------------------------------
NO_IMPLEMENTATION = _c("MH560", "node has no implementation (give one, --impl or --synthetic)")
IMPORT_IMPLEMENTATION = _c("MH561", "implementation cannot be imported")
TOO_FEW_CORES = _c("MH562", "more model processors than available cores")
ISOLATION_NONE_PROCESSORS = _c("MH563", "--isolation none runs one processor only")
STUBS_EXIST = _c("MH564", "nodes.py exists and is never overwritten")
RUN_EVENT_TRIGGERED = _c("MH565", "the runtime does not release processes by message arrival")
RUN_EDF_PROTOCOLS = _c("MH566", "process isolation on an EDF processor does not run shared "
                       "data locking or non-preemptive code")
RUN_UNPROVEN_CHANGE = _c("MH567", "a declared mode transition is not proven for this way of "
                         "running")

# --- ML1xx-ML2xx: CDL front end and expansion -------------------------------------------
CDL_SYNTAX = _c("ML101", "CDL syntax error")
CDL_ENCODING = _c("ML102", "CDL file is not valid UTF-8 text")
CDL_IO = _c("ML103", "CDL file cannot be read")
CDL_LIBRARY = _c("ML104", "CDL library folder or file missing")
CDL_BINARY = _c("ML105", "CDL file holds binary data")
CDL_STATEMENT = _c("ML106", "unknown or malformed CDL statement")
CDL_UNKNOWN_NAME = _c("ML201", "unknown CDL name (agent class, assemblage or instance)")
CDL_PRIVATE_NAME = _c("ML202", "name exists only as another file's private '$' name")
CDL_UNRESOLVED_PARAM = _c("ML203", "pushed-up parameter has no value on the instantiation path")
CDL_UNBOUND_BP = _c("ML204", "binding point is not bound to a device")
CDL_FSA_NO_START = _c("ML205", "FSA has no Start state")
CDL_FSA_BAD_STATE = _c("ML206", "FSA rule names an unknown state")
CDL_UNCONNECTED = _c("ML207", "agent input is not connected")
CDL_NOT_AGENT = _c("ML208", "name does not denote an agent")
CDL_GROUP_SOURCE = _c("ML209", "group used as a source has no single non-void member")
CDL_UNKNOWN_INPUT = _c("ML210", "argument names no input of the class")
CDL_CYCLE = _c("ML211", "agent reaches itself (instantiation cycle)")
CDL_NO_ROOT = _c("ML212", "mission has no configuration root")

# --- ML3xx-ML4xx: CNL, profile and translation -------------------------------------------
CNL_SYNTAX = _c("ML301", "CNL syntax error")
CNL_ENCODING = _c("ML302", "CNL file is not valid UTF-8 text")
CNL_IO = _c("ML303", "input file cannot be read")
CNL_UNTERMINATED = _c("ML304", "procedure not terminated by 'pend'")
CNL_DUPLICATE_NODE = _c("ML305", "node defined twice")
CNL_UNKNOWN_SOURCE = _c("ML306", "link source names no node of the network")
CNL_DUPLICATE_PROC = _c("ML307", "procedure defined twice")
CNL_FSA_UNRECOGNISED = _c("ML308", "FSA code not recognised; FSA node treated as a plain node")
CNL_NO_MODULE = _c("ML309", "CNL network has no 'modulename'")
NETWORK_JSON = _c("ML310", "network JSON is malformed or not in the cnlnet2json/1 schema")
PROFILE_SYNTAX = _c("ML320", "timing profile is not valid TOML")
PROFILE_UNKNOWN_KEY = _c("ML321", "unknown key or table in the timing profile")
PROFILE_BAD_TIME = _c("ML322", "bad time in the timing profile")
PROFILE_UNKNOWN_PROC = _c("ML323", "timing profile names an unknown procedure")
PROFILE_UNKNOWN_NODE = _c("ML324", "timing profile names a node the network does not have")
PROFILE_BAD_VALUE = _c("ML325", "value of the wrong kind in the timing profile")
PERIOD_MISSING = _c("ML401", "node with no inputs has no period")
PERIOD_UNREACHED = _c("ML402", "nodes that no critical node reaches")
EXEC_MISSING = _c("ML403", "procedure has no execution time")
TRANSLATE_OUTPUT = _c("ML404", "output cannot be written")
TRANSLATE_INPUT_KIND = _c("ML405", "input is neither a .cdl, .cnl nor .json network")
TRANSLATE_NO_NETWORK = _c("ML406", "mission produced no robot network")
TRANSLATE_INVALID = _c("ML407", "generated model does not validate")
TRANSLATE_BAD_OPTION = _c("ML408", "bad command-line value")
TEAM_PARTIAL = _c("ML409", "team model leaves out per-robot constraints or alternatives")
FSA_PRODUCT_LIMIT = _c("ML410", "FSA state combinations exceed the limit; one mode per FSA "
                       "state instead (over-estimated task sets)")
FSA_TRIGGER_NO_NODE = _c("ML411", "FSA rule trigger is no node of the network; its mode "
                         "transitions are left out")
HARDWARE_INVALID = _c("ML330", "hardware file is not valid (TOML, keys, kinds)")
HARDWARE_EXPRESSION = _c("ML331", "bad quantity, period choice or constraint in the hardware file")
HARDWARE_NO_PERIOD = _c("ML332", "no period choice meets the hardware constraint")
HARDWARE_CONFLICT = _c("ML333", "period both deduced from the hardware and given in the profile")
HARDWARE_UNUSED = _c("ML334", "hardware deduction matches no node of the network")
ALTERNATIVES_INVALID = _c("ML335", "alternatives file is not valid")

# --- MH6xx: synthesis (free choices, quantities, constraints; metah synthesize) --------
UNKNOWN_UNIT = _c("MH601", "unknown unit")
DIMENSION = _c("MH602", "quantities of different dimensions combined or compared")
UNKNOWN_QUANTITY = _c("MH604", "unknown constant, parameter or process in an expression")
UNKNOWN_PROCESS_ATTRIBUTE = _c("MH605", "expressions use only .period, .deadline, .response")
BAD_PERIOD_DOMAIN = _c("MH606", "free period with no values, a bad range or a bad step")
NOT_FREE_ATTRIBUTE = _c("MH607", "only 'period' can be free (one of / step)")
BAD_PARAMETER = _c("MH608", "parameter range or step is invalid")
NOT_CONSTANT = _c("MH609", "constant or bound uses a parameter or a process attribute")
DIVISION_BY_ZERO = _c("MH610", "division by zero in a constant expression")
UNIT_NAME_CLASH = _c("MH611", "constant or parameter named like a unit")
HARMONIC_INFINITE = _c("MH612", "harmonic periods need finite period domains")
BAD_CHOICE = _c("MH613", "malformed choice (options, processes or nodes)")
NOT_INTERCHANGEABLE = _c("MH614", "options of a choice feed different in-ports")
PRIORITY_FREE_IGNORED = _c("MH615", "'priority => free' on a processor that derives priorities")
FREE_MODEL = _c("MH616", "the model has free choices this command cannot decide")

# --- ML5xx: overlays (worlds) and the robot simulator's TOML ------------------------------
OVERLAY_IO = _c("ML501", "overlay file cannot be read or is not UTF-8 text")
OVERLAY_UNKNOWN = _c("ML502", "unknown overlay entry (left out of the world)")
OVERLAY_MALFORMED = _c("ML503", "malformed overlay entry (left out of the world)")
OVERLAY_EXTERNAL = _c("ML504", "overlay refers to a file the simulator does not load")
ROBOT_SYNTAX = _c("ML520", "robot TOML is not valid TOML")
ROBOT_UNKNOWN_KEY = _c("ML521", "unknown key or table in the robot TOML")
ROBOT_BAD_VALUE = _c("ML522", "value of the wrong kind or out of range in the robot TOML")
ROBOT_NO_PLACE = _c("ML523", "robot TOML names a place the overlay does not have")
WORLD_MAP = _c("ML530", "the model's .map.json (node configuration) cannot be read")

# --- ML6xx: behaviour library (node implementations) --------------------------------------
BEHAVIOR_MISSING = _c("ML601", "no implementation of this MissionLab procedure")
BEHAVIOR_BAD_CONST = _c("ML603", "link constant the behaviour library cannot read")
CALIBRATE_INPUT = _c("ML701", "metah calibrate cannot use this input")
CALIBRATE_NODE = _c("ML702", "a node failed while being calibrated")
