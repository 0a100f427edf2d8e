"""Timing profiles: execution times, critical-node periods and the processor (TOML).

Schema (``docs/mlab2mh.md`` has the full description)::

    schema = "mlab2mh-profile/1"          # optional
    [processor]                           # optional; defaults shown
    name = "robot_cpu"
    scheduling = "rate_monotonic"         # or deadline_monotonic, fixed_priority, edf
    context_switch = "0 us"
    dispatch_overhead = "0 us"
    [execution]
    fsa = "0.2 ms"                        # every generated FSA procedure (<fsa>_proc)
    [execution.procedures]                # per CNL procedure; "worst" or "best .. worst"
    GET_LOCATION = "2 ms"
    [execution.nodes]                     # per node (original MissionLab name); wins
    "$AN_3172" = "3 ms"
    [periods.procedures]                  # critical nodes by procedure
    DETECT_OBSTACLES = "100 ms"
    [periods.nodes]                       # critical nodes by node name; wins
    extract_goal = "500 ms"

Times are strings with a unit, parsed exactly to integer nanoseconds. The file is
machine-writable: :func:`dump_profile` writes a profile that :func:`parse_profile` reads
back equal: the format ``metah calibrate`` writes (``metah_py/commands/calibrate.py``).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.lang.times import TimeError
from metah_py.lang.times import format_time as _mh_format_time
from metah_py.lang.times import parse_time as _mh_parse_time
from metah_py.model import ExecTime, Scheduling

SCHEMA = "mlab2mh-profile/1"
FSA_KEY = "fsa"


class TimeSyntaxError(ValueError):
    """A time string that is malformed, negative or not a whole number of nanoseconds."""


def parse_time(text: str) -> int:
    """``"3.25 ms"`` -> 3_250_000: the exact ``.mh`` time parser
    (:func:`metah_py.lang.times.parse_time`), non-negative."""
    try:
        return _mh_parse_time(text)
    except TimeError as exc:
        raise TimeSyntaxError(str(exc)) from exc


def parse_exec(text: str) -> ExecTime:
    """``"2 ms"`` or ``"1 ms .. 2 ms"`` (best .. worst)."""
    if ".." in text:
        lo, hi = text.split("..", 1)
        best, worst = parse_time(lo), parse_time(hi)
        if best > worst:
            raise TimeSyntaxError(f"'{text}': best-case time exceeds the worst case")
        return ExecTime(worst=worst, best=best)
    return ExecTime(worst=parse_time(text))


def format_time(ns: int) -> str:
    """The canonical ``.mh`` rendering (``"3.25 ms"``); round-trips through
    :func:`parse_time`."""
    return _mh_format_time(ns)


def format_exec(t: ExecTime) -> str:
    if t.best is None:
        return format_time(t.worst)
    return f"{format_time(t.best)} .. {format_time(t.worst)}"


@dataclass(frozen=True, slots=True)
class ProcessorSpec:
    name: str = "robot_cpu"
    scheduling: Scheduling = Scheduling.RATE_MONOTONIC
    context_switch_ns: int = 0
    dispatch_overhead_ns: int = 0


@dataclass(frozen=True, slots=True)
class Profile:
    """A parsed timing profile. Keys are original MissionLab names."""

    processor: ProcessorSpec = field(default_factory=ProcessorSpec)
    fsa_exec: ExecTime | None = None
    exec_procs: dict[str, ExecTime] = field(default_factory=dict)
    exec_nodes: dict[str, ExecTime] = field(default_factory=dict)
    period_procs: dict[str, int] = field(default_factory=dict)
    period_nodes: dict[str, int] = field(default_factory=dict)
    path: str = field(default="<profile>", compare=False)
    spans: dict[tuple[str, ...], Span] = field(default_factory=dict, compare=False)

    def span(self, *key: str) -> Span:
        return self.spans.get(key) or self.spans.get(key[:-1]) or Span(self.path, 1, 1)


# --------------------------------------------------------------------------- reading


def load_profile(path: Path, diags: Diagnostics) -> Profile | None:
    """Read and check a profile file; ``None`` (with located diagnostics) on error."""
    spath = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        diags.error(Span(spath, 1, 1), codes.CNL_IO,
                    f"cannot read profile: {exc.strerror or exc}")
        return None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        diags.error(Span(spath, line, 1), codes.PROFILE_SYNTAX,
                    "profile is not UTF-8 text")
        return None
    return parse_profile(text, spath, diags)


_TOML_POS = re.compile(r"\(at line (\d+), column (\d+)\)")


def read_toml(text: str, path: str, diags: Diagnostics, code: codes.Code, what: str
              ) -> dict[str, Any] | None:
    """The TOML document, or ``None`` with one located error (``code``) naming ``what``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _TOML_POS.search(msg)
        where = Span(path, int(m.group(1)), int(m.group(2))) if m else Span(path, 1, 1)
        diags.error(where, code, f"{what} is not valid TOML: " + _TOML_POS.sub("", msg).strip())
        return None


def read_toml_file(path: Path, diags: Diagnostics, code: codes.Code, what: str
                   ) -> tuple[str, dict[str, Any]] | None:
    """``(text, document)`` of a TOML file, or ``None`` with one located error (``code``)
    naming ``what``: unreadable, not UTF-8 (at the line of the first bad byte), or not
    TOML (at the parser's position)."""
    spath = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        diags.error(Span(spath, 1, 1), code, f"cannot read {what}: {exc.strerror or exc}")
        return None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        diags.error(Span(spath, line, 1), code, f"{what} is not UTF-8 text")
        return None
    doc = read_toml(text, spath, diags, code, what)
    return None if doc is None else (text, doc)


def parse_profile(text: str, path: str, diags: Diagnostics) -> Profile | None:
    doc = read_toml(text, path, diags, codes.PROFILE_SYNTAX, "profile")
    if doc is None:
        return None
    spans = _locate(text, path)
    before = len(diags.errors)
    r = _Reader(path, spans, diags)

    def span(*key: str) -> Span:
        return r.span(key)

    r.keys(doc, (), {"schema", "processor", "execution", "periods"})
    schema = doc.get("schema", SCHEMA)
    if schema != SCHEMA:
        diags.error(span("schema"), codes.PROFILE_BAD_VALUE,
                    f"schema must be \"{SCHEMA}\", not {schema!r}")
    proc = ProcessorSpec()
    ptab = r.table(doc, ("processor",))
    if ptab is not None:
        r.keys(ptab, ("processor",),
               {"name", "scheduling", "context_switch", "dispatch_overhead"})
        name = ptab.get("name", proc.name)
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
            diags.error(span("processor", "name"), codes.PROFILE_BAD_VALUE,
                        f"processor name must be an identifier, not {name!r}")
            name = proc.name
        sched = ptab.get("scheduling", proc.scheduling.value)
        scheduling = proc.scheduling
        try:
            scheduling = Scheduling(sched)
        except ValueError:
            allowed = ", ".join(s.value for s in Scheduling)
            diags.error(span("processor", "scheduling"), codes.PROFILE_BAD_VALUE,
                        f"scheduling must be one of {allowed}, not {sched!r}")
        cs = r.time(ptab, ("processor", "context_switch"))
        do = r.time(ptab, ("processor", "dispatch_overhead"))
        proc = ProcessorSpec(name, scheduling, cs or 0, do or 0)
    fsa_exec: ExecTime | None = None
    exec_procs: dict[str, ExecTime] = {}
    exec_nodes: dict[str, ExecTime] = {}
    etab = r.table(doc, ("execution",))
    if etab is not None:
        r.keys(etab, ("execution",), {FSA_KEY, "procedures", "nodes"})
        if FSA_KEY in etab:
            fsa_exec = r.exec(etab, ("execution", FSA_KEY))
        exec_procs = r.exec_table(etab, ("execution", "procedures"))
        exec_nodes = r.exec_table(etab, ("execution", "nodes"))
    period_procs: dict[str, int] = {}
    period_nodes: dict[str, int] = {}
    ttab = r.table(doc, ("periods",))
    if ttab is not None:
        r.keys(ttab, ("periods",), {"procedures", "nodes"})
        period_procs = r.period_table(ttab, ("periods", "procedures"))
        period_nodes = r.period_table(ttab, ("periods", "nodes"))
    if len(diags.errors) > before:
        return None
    return Profile(proc, fsa_exec, exec_procs, exec_nodes, period_procs, period_nodes,
                   path, spans)


class _Reader:
    """Typed access to a TOML document with located errors (shared by the robot TOML)."""

    unknown_code = codes.PROFILE_UNKNOWN_KEY
    bad_code = codes.PROFILE_BAD_VALUE

    def __init__(self, path: str, spans: dict[tuple[str, ...], Span], diags: Diagnostics):
        self.path = path
        self.spans = spans
        self.diags = diags

    def span(self, key: tuple[str, ...]) -> Span:
        for i in range(len(key), 0, -1):
            s = self.spans.get(key[:i])
            if s is not None:
                return s
        return Span(self.path, 1, 1)

    def keys(self, tab: dict[str, Any], where: tuple[str, ...], allowed: set[str]) -> None:
        for k in tab:
            if k not in allowed:
                place = "[" + ".".join(where) + "]" if where else "the top level"
                self.diags.error(
                    self.span((*where, k)), self.unknown_code,
                    f"unknown key '{k}' in {place}; expected one of {', '.join(sorted(allowed))}",
                )

    def table(self, tab: dict[str, Any], key: tuple[str, ...]) -> dict[str, Any] | None:
        value = tab.get(key[-1])
        if value is None:
            return None
        if not isinstance(value, dict):
            self.diags.error(self.span(key), self.bad_code,
                             f"'{'.'.join(key)}' must be a table")
            return None
        return value

    def _string(self, tab: dict[str, Any], key: tuple[str, ...]) -> str | None:
        value = tab.get(key[-1])
        if not isinstance(value, str):
            self.diags.error(
                self.span(key), codes.PROFILE_BAD_VALUE,
                f"'{'.'.join(key)}' must be a time string with a unit such as \"12 ms\", "
                f"not {value!r}",
            )
            return None
        return value

    def time(self, tab: dict[str, Any], key: tuple[str, ...]) -> int | None:
        if key[-1] not in tab:
            return None
        text = self._string(tab, key)
        if text is None:
            return None
        try:
            return parse_time(text)
        except TimeSyntaxError as exc:
            self.diags.error(self.span(key), codes.PROFILE_BAD_TIME, str(exc))
            return None

    def exec(self, tab: dict[str, Any], key: tuple[str, ...]) -> ExecTime | None:
        text = self._string(tab, key)
        if text is None:
            return None
        try:
            return parse_exec(text)
        except TimeSyntaxError as exc:
            self.diags.error(self.span(key), codes.PROFILE_BAD_TIME, str(exc))
            return None

    def exec_table(self, tab: dict[str, Any], key: tuple[str, ...]) -> dict[str, ExecTime]:
        sub = self.table(tab, key)
        out: dict[str, ExecTime] = {}
        for k in sub or {}:
            t = self.exec(sub or {}, (*key, k))
            if t is not None:
                out[k] = t
        return out

    def period_table(self, tab: dict[str, Any], key: tuple[str, ...]) -> dict[str, int]:
        sub = self.table(tab, key)
        out: dict[str, int] = {}
        for k in sub or {}:
            t = self.time(sub or {}, (*key, k))
            if t is None:
                continue
            if t <= 0:
                self.diags.error(self.span((*key, k)), codes.PROFILE_BAD_TIME,
                                 f"period of '{k}' must be positive")
                continue
            out[k] = t
        return out


_HEADER = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]\s*(#.*)?$")
_KEYLINE = re.compile(r"""^\s*((?:"(?:[^"\\]|\\.)*"|'[^']*'|[A-Za-z0-9_\-]+)"""
                      r"""(?:\s*\.\s*(?:"(?:[^"\\]|\\.)*"|'[^']*'|[A-Za-z0-9_\-]+))*)\s*=""")
_KEYPART = re.compile(r'"((?:[^"\\]|\\.)*)"|\'([^\']*)\'|([A-Za-z0-9_\-]+)')


def _split_key(text: str) -> tuple[str, ...]:
    parts = []
    for m in _KEYPART.finditer(text):
        if m.group(1) is not None:
            parts.append(m.group(1).encode().decode("unicode_escape"))
        elif m.group(2) is not None:
            parts.append(m.group(2))
        else:
            parts.append(m.group(3))
    return tuple(parts)


def _locate(text: str, path: str) -> dict[tuple[str, ...], Span]:
    """Best-effort positions of tables and keys (tomllib reports none)."""
    spans: dict[tuple[str, ...], Span] = {}
    table: tuple[str, ...] = ()
    for i, line in enumerate(text.split("\n"), start=1):
        m = _HEADER.match(line)
        if m is not None:
            table = _split_key(m.group(1))
            spans.setdefault(table, Span(path, i, line.index("[") + 1))
            continue
        k = _KEYLINE.match(line)
        if k is not None:
            key = (*table, *_split_key(k.group(1)))
            col = len(line) - len(line.lstrip()) + 1
            spans.setdefault(key, Span(path, i, col))
            for j in range(len(table) + 1, len(key)):
                spans.setdefault(key[:j], Span(path, i, col))
    return spans


# --------------------------------------------------------------------------- checks


def check_names(
    profile: Profile,
    known_procs: Iterable[str] | None,
    known_nodes: Iterable[str],
    diags: Diagnostics,
) -> None:
    """Profile entries naming unknown procedures (errors, when a procedure index is
    known) or nodes no translated network has (warnings)."""
    if known_procs is not None:
        procs = set(known_procs)
        for table, entries in (("execution", profile.exec_procs),
                               ("periods", profile.period_procs)):
            for name in sorted(entries):
                if name not in procs:
                    diags.error(
                        profile.span(table, "procedures", name),
                        codes.PROFILE_UNKNOWN_PROC,
                        f"[{table}.procedures] names '{name}', which is no procedure of the "
                        "library or the network",
                    )
    nodes = set(known_nodes)
    for table, nentries in (("execution", profile.exec_nodes), ("periods", profile.period_nodes)):
        for name in sorted(nentries):
            if name not in nodes:
                diags.warning(
                    profile.span(table, "nodes", name),
                    codes.PROFILE_UNKNOWN_NODE,
                    f"[{table}.nodes] names '{name}', which is no node of the translated "
                    "network(s)",
                )


# --------------------------------------------------------------------------- writing


def _toml_key(k: str) -> str:
    if re.fullmatch(r"[A-Za-z0-9_\-]+", k):
        return k
    return '"' + k.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dump_profile(p: Profile, header: str = "") -> str:
    """Deterministic TOML text of a profile (sorted keys); parses back equal."""
    out: list[str] = []
    for line in header.splitlines():
        out.append(f"# {line}".rstrip())
    out.append(f'schema = "{SCHEMA}"')
    out.append("")
    out.append("[processor]")
    out.append(f'name = "{p.processor.name}"')
    out.append(f'scheduling = "{p.processor.scheduling.value}"')
    out.append(f'context_switch = "{format_time(p.processor.context_switch_ns)}"')
    out.append(f'dispatch_overhead = "{format_time(p.processor.dispatch_overhead_ns)}"')
    out.append("")
    out.append("[execution]")
    if p.fsa_exec is not None:
        out.append(f'{FSA_KEY} = "{format_exec(p.fsa_exec)}"')
    for title, exec_entries in (("execution.procedures", p.exec_procs),
                                ("execution.nodes", p.exec_nodes)):
        out.append("")
        out.append(f"[{title}]")
        for k in sorted(exec_entries):
            out.append(f'{_toml_key(k)} = "{format_exec(exec_entries[k])}"')
    for title, per_entries in (("periods.procedures", p.period_procs),
                               ("periods.nodes", p.period_nodes)):
        out.append("")
        out.append(f"[{title}]")
        for k in sorted(per_entries):
            out.append(f'{_toml_key(k)} = "{format_time(per_entries[k])}"')
    return "\n".join(out) + "\n"
