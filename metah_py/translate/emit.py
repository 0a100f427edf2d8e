"""Robot network -> :class:`~metah_py.model.System` (one ``.mh`` model per robot).

Steps (``docs/mlab2mh.md``):

1. periods (:mod:`.periods`), execution times (profile, per node then per procedure,
   ``fsa`` for generated FSA procedures, then ``--default-exec-time``);
2. grouping: one process per distinct period, named ``rate_<period>`` (``rate_100ms``,
   ``rate_3_25ms``), whose execution time is the sum of its nodes (``nodes => (...)``);
3. connections: one per (producer node, consumer process) for every link that crosses
   processes, from out-port ``<node>`` of the producer's process to in-port ``<node>`` of
   the consumer's process, typed with the producer procedure's output type;
4. modes: one per state of every recovered FSA (:func:`.periods.active_nodes`); the
   ``Start`` state of the first top-level FSA is initial.

MissionLab names contain ``$ * - .``: :class:`Namer` maps them deterministically and
collision-free to ``.mh`` identifiers; :func:`name_map` keeps the originals.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from metah_py import behaviors, codes
from metah_py.diagnostics import Diagnostics
from metah_py.lang.parser import keywords
from metah_py.lang.times import UNIT_NS
from metah_py.model import (
    Application,
    Binding,
    Connection,
    ExecTime,
    Mode,
    ModeTransition,
    Node,
    Port,
    PortDirection,
    PortKind,
    Process,
    Processor,
    Scheduling,
    System,
    TypeDef,
)
from metah_py.translate.cnl import ProcedureIndex
from metah_py.translate.fsa_modes import (
    MAX_COMBINATIONS,
    Machine,
    TooManyCombinations,
    Transition,
    always_true_triggers,
    machine,
    reachable_product,
)
from metah_py.translate.network import Network
from metah_py.translate.nodes import node_configs, topo_members
from metah_py.translate.periods import (
    Activation,
    Periods,
    derive_periods,
    located,
    top_level_fsas,
)
from metah_py.translate.profile import Profile, format_time

# Words of the .mh language (derived from its grammar) and time units: an identifier must
# not be one.
KEYWORDS = keywords() | frozenset(UNIT_NS)
FALLBACK_TYPE = "cnl_value"

# Types whose CDL name differs from the CNL one (FORMATS.md §3).
CDL_TO_CNL_TYPE = {"boolean": "bool", "location": "Vector", "string": "CNLString_t"}


class Namer:
    """Deterministic, collision-free mapping of MissionLab names to ``.mh`` identifiers.

    ``$`` is dropped, ``*`` becomes ``_star``, every run of other characters outside
    ``[A-Za-z0-9_]`` becomes one ``_`` (none at the end); a leading digit or ``_`` gets
    the prefix ``n``, a keyword the suffix ``_``. Names that are already identifiers keep
    themselves; the others are assigned in sorted order and a clash gets ``_2``, ``_3``.
    """

    def __init__(self, taken: Iterable[str] = ()) -> None:
        self.taken: set[str] = set(taken)
        self.table: dict[str, str] = {}

    @staticmethod
    def base(name: str) -> str:
        s = name.replace("$", "").replace("*", "_star")
        if s != name or re.search(r"[^A-Za-z0-9_]", s):
            s = re.sub(r"[^A-Za-z0-9_]+", "_", s).rstrip("_")
        if not s:
            s = "n"
        if not re.match(r"[A-Za-z]", s):
            s = "n" + s
        if s in KEYWORDS:
            s += "_"
        return s

    def assign(self, names: Iterable[str]) -> dict[str, str]:
        todo = sorted(set(names) - set(self.table))
        valid = [n for n in todo if self.base(n) == n]
        for n in valid + [n for n in todo if self.base(n) != n]:
            b = self.base(n)
            cand, k = b, 1
            while cand in self.taken:
                k += 1
                cand = f"{b}_{k}"
            self.taken.add(cand)
            self.table[n] = cand
        return self.table

    def fresh(self, name: str) -> str:
        """A new identifier based on ``name`` at every call (for names that may repeat,
        such as FSA state labels)."""
        b = self.base(name)
        cand, k = b, 1
        while cand in self.taken:
            k += 1
            cand = f"{b}_{k}"
        self.taken.add(cand)
        return cand

    def __getitem__(self, name: str) -> str:
        if name not in self.table:
            self.assign([name])
        return self.table[name]


@dataclass(frozen=True, slots=True)
class Options:
    default_period_ns: int | None = None
    default_exec: ExecTime | None = None


@dataclass(frozen=True, slots=True)
class FsaTransition:
    """A mode change ``source -> target`` when ``trigger`` (the MissionLab node) is true:
    the FSAs ``fsas`` leave their states (one FSA: its rule ``priority`` fires; several: a
    trigger they share moves them in the same cycle). ``process``/``port`` carry the
    trigger in the model (``None``: the trigger is no node of the network). ``in_model``:
    written as ``mode source -> target when process.port;`` (the language allows one
    target per mode and event, so the single moves on a shared trigger stay in the map)."""

    source: str
    target: str
    fsas: tuple[str, ...]
    trigger: str
    priority: int
    process: str | None
    port: str | None
    in_model: bool = True

    def to_json(self) -> dict[str, Any]:
        return {"from": self.source, "to": self.target, "fsas": list(self.fsas),
                "trigger": self.trigger, "priority": self.priority,
                "process": self.process, "port": self.port, "in_model": self.in_model}


@dataclass(frozen=True, slots=True)
class Translation:
    """The model of one robot plus what a reader needs to map it back."""

    system: System
    network: Network
    periods: Periods
    app_name: str
    node_names: dict[str, str]  # original -> identifier
    mode_origin: dict[str, tuple[str, str, str]]  # mode -> (fsa node, state, label)
    process_members: dict[str, tuple[str, ...]] = field(default_factory=dict)
    # identifier -> the node's run-time configuration (docs/mlab2mh.md, Running)
    node_config: dict[str, dict[str, Any]] = field(default_factory=dict)
    # mode -> (fsa node, state, label) of every FSA of its combination (product modes;
    # per-FSA modes: the one FSA state of mode_origin)
    mode_states: dict[str, tuple[tuple[str, str, str], ...]] = field(default_factory=dict)
    transitions: tuple[FsaTransition, ...] = ()
    # "product" (modes are reachable combinations of the top-level FSAs), "per-fsa" (one
    # mode per FSA state: the product exceeded its limit) or "none" (no FSA)
    mode_scheme: str = "none"

    def name_map(self) -> dict[str, Any]:
        """The ``.map.json`` document: identifiers -> original MissionLab names."""
        procs = {p.name: p for p in self.system.processes}
        return {
            "schema": "mlab2mh-map/1",
            "module": self.network.module,
            "application": self.app_name,
            "origin": self.network.origin.path,
            "processes": {
                name: {
                    "period": format_time(procs[name].period_ns or 0),
                    "nodes": list(members),
                }
                for name, members in self.process_members.items()
            },
            "nodes": {ident: orig for orig, ident in sorted(self.node_names.items(),
                                                            key=lambda kv: kv[1])},
            "modes": {
                m: {"fsa": f, "state": s, "label": lab,
                    "combination": [{"fsa": cf, "state": cs, "label": cl}
                                    for cf, cs, cl in self.mode_states.get(m, ((f, s, lab),))]}
                for m, (f, s, lab) in self.mode_origin.items()
            },
            "mode_scheme": self.mode_scheme,
            "transitions": [t.to_json() for t in self.transitions],
            "node_config": self.node_config,
        }


def exec_times(net: Network, profile: Profile, opts: Options) -> tuple[dict[str, ExecTime],
                                                                    list[str]]:
    """Execution time per node, and the procedures that have none (sorted)."""
    generated = {p.name for p in net.procedures}
    times: dict[str, ExecTime] = {}
    missing: set[str] = set()
    for n in net.nodes:
        t = profile.exec_nodes.get(n.name) or profile.exec_procs.get(n.proc)
        if t is None and n.proc in generated:
            t = profile.fsa_exec
        if t is None:
            t = opts.default_exec
        if t is None:
            missing.add(n.proc)
            continue
        times[n.name] = t
    return times, sorted(missing)


def missing_exec_message(missing_by_net: dict[str, list[str]], generated: set[str]) -> str:
    procs = sorted({p for ps in missing_by_net.values() for p in ps})
    fsa = [p for p in procs if p in generated]
    plain = [p for p in procs if p not in generated]
    parts = []
    if plain:
        parts.append(", ".join(plain))
    if fsa:
        parts.append(f"{len(fsa)} generated FSA procedure(s) ({', '.join(fsa)}; key "
                     "[execution] fsa)")
    return (f"{len(procs)} procedure(s) have no execution time: {'; '.join(parts)}; add them "
            "to [execution.procedures] or use --default-exec-time")


def output_type(net: Network, index: ProcedureIndex, proc: str) -> str:
    for p in net.procedures:
        if p.name == proc:
            return p.output
    t = index.output_type(proc)
    if t is None:
        return FALLBACK_TYPE
    return CDL_TO_CNL_TYPE.get(t, t)


def _rate_name(period_ns: int) -> str:
    return "rate_" + format_time(period_ns).replace(" ", "").replace(".", "_")


def translate_network(
    net: Network,
    profile: Profile,
    index: ProcedureIndex,
    opts: Options,
    diags: Diagnostics,
    node_times: dict[str, ExecTime] | None = None,
) -> Translation | None:
    """Build the ``.mh`` model of one robot network; ``None`` with diagnostics on error.

    ``node_times`` (node -> time) may be passed when the caller already checked them.
    """
    periods = derive_periods(net, profile, opts.default_period_ns, diags)
    if node_times is None:
        node_times, missing = exec_times(net, profile, opts)
        if missing:
            culprit = next(n for n in net.nodes if n.proc in missing)
            diags.error(
                located(culprit.span, net.origin), codes.EXEC_MISSING,
                f"network '{net.module}': " + missing_exec_message(
                    {net.module: missing}, {p.name for p in net.procedures}),
            )
            return None
    if periods is None:
        return None
    names = Namer()
    names.assign(n.name for n in net.nodes)
    node_id = names.table
    # 2. grouping
    by_period: dict[int, list[str]] = {}
    for n in net.nodes:
        by_period.setdefault(periods.periods[n.name], []).append(n.name)
    proc_of: dict[str, str] = {}
    members: dict[str, tuple[str, ...]] = {}
    ordered = sorted(by_period)
    for per in ordered:
        pname = _rate_name(per)
        members[pname] = topo_members(net, by_period[per])
        for member in by_period[per]:
            proc_of[member] = pname
    node_by_name = {n.name: n for n in net.nodes}
    # 4. modes (before the ports: every transition's trigger gets an out-port)
    fm = fsa_modes(net, members, node_id, proc_of, diags)
    # 3. connections and ports
    out_ports: dict[str, dict[str, str]] = {p: {} for p in members}  # proc -> port -> type
    in_ports: dict[str, dict[str, str]] = {p: {} for p in members}
    for trig in sorted(fm.trigger_nodes):
        out_ports[proc_of[trig]][node_id[trig]] = Namer.base(
            output_type(net, index, node_by_name[trig].proc))
    conns: set[tuple[str, str, str, str]] = set()
    for lk in net.links:
        src = lk.source.node
        if src is None or src not in proc_of or lk.node not in proc_of:
            continue
        a, b = proc_of[src], proc_of[lk.node]
        if a == b:
            continue
        port = node_id[src]
        ptype = Namer.base(output_type(net, index, node_by_name[src].proc))
        out_ports[a][port] = ptype
        in_ports[b][port] = ptype
        conns.add((a, port, b, port))
    types = sorted({t for d in (*out_ports.values(), *in_ports.values()) for t in d.values()})
    fixed_prio = profile.processor.scheduling is Scheduling.FIXED_PRIORITY
    processes: list[Process] = []
    generated = {p.name for p in net.procedures}
    for rank, per in enumerate(ordered):
        pname = _rate_name(per)
        ports = tuple(
            [Port(n, PortDirection.IN, PortKind.DATA, t)
             for n, t in sorted(in_ports[pname].items())]
            + [Port(n, PortDirection.OUT, PortKind.DATA, t)
               for n, t in sorted(out_ports[pname].items())]
        )
        nodes = tuple(Node(node_id[n], node_times[n],
                           implementation=behaviors.implementation(net.node(n).proc,
                                                                   net.node(n).proc in generated))
                      for n in members[pname])
        processes.append(Process(
            pname, ports=ports, period_ns=per, nodes=nodes,
            priority=len(ordered) - rank if fixed_prio else None,
        ))
    rank_of = {_rate_name(per): i for i, per in enumerate(ordered)}
    app_name = Namer([*members, profile.processor.name, *types])[net.module or "robot"]
    app = Application(
        app_name,
        processes=tuple(members),
        connections=tuple(Connection(*c) for c in sorted(
            conns, key=lambda c: (rank_of[c[0]], c[1], rank_of[c[2]]))),
        bindings=(Binding(profile.processor.name),),
        modes=fm.modes,
        transitions=tuple(ModeTransition(t.source, t.target, t.process, t.port)
                          for t in fm.transitions
                          if t.in_model and t.process is not None and t.port is not None),
    )
    cpu = Processor(
        profile.processor.name,
        profile.processor.scheduling,
        profile.processor.context_switch_ns,
        profile.processor.dispatch_overhead_ns,
    )
    system = System(
        types=tuple(TypeDef(t) for t in types),
        processors=(cpu,),
        processes=tuple(processes),
        applications=(app,),
        path=net.origin.path,
    )
    configs = node_configs(net, node_id, proc_of, fm.origin, fm.drives, fm.trigger_nodes,
                           fm.switch, fm.states)
    return Translation(system, net, periods, app_name, dict(node_id), fm.origin, members,
                       configs, fm.states, fm.transitions, fm.scheme)


@dataclass(frozen=True, slots=True)
class FsaModes:
    """The modes of one robot and what the map and the node configurations need."""

    modes: tuple[Mode, ...]
    origin: dict[str, tuple[str, str, str]]
    states: dict[str, tuple[tuple[str, str, str], ...]]
    transitions: tuple[FsaTransition, ...]
    scheme: str
    drives: str | None
    trigger_nodes: frozenset[str]
    # FSA node -> mode -> target state name -> the mode that FSA's move leads to
    switch: dict[str, dict[str, dict[str, str]]]


def _mode_of(members: dict[str, tuple[str, ...]], node_id: dict[str, str], name: str,
             initial: bool, active: set[str]) -> Mode:
    procs_on = [p for p in members if any(n in active for n in members[p])]
    pairs: list[tuple[str, str]] = []
    for p in procs_on:
        if not all(n in active for n in members[p]):
            pairs.extend((p, node_id[n]) for n in members[p] if n in active)
    return Mode(name, initial=initial, processes=tuple(procs_on), nodes=tuple(pairs))


def fsa_modes(net: Network, members: dict[str, tuple[str, ...]], node_id: dict[str, str],
              proc_of: dict[str, str], diags: Diagnostics,
              limit: int = MAX_COMBINATIONS) -> FsaModes:
    """Modes and mode transitions of one robot network (``docs/mlab2mh.md``, Modes).

    The reachable combinations of the top-level FSAs' states (:mod:`.fsa_modes`), each
    mode the nodes active with every top-level FSA in its state (sub-FSAs follow all
    their inputs), one transition per live rule of each FSA at each combination. Beyond
    ``limit`` combinations: one mode per state of every FSA (the per-FSA over-estimate),
    with warning ML410."""
    top = top_level_fsas(net)
    if not top:
        return FsaModes((), {}, {}, (), "none", None, frozenset(), {})
    activation = Activation(net)
    always = always_true_triggers(net)
    machines = [machine(f, always.__contains__) for f in top]
    mode_names = Namer()
    modes: list[Mode] = []
    origin: dict[str, tuple[str, str, str]] = {}
    states: dict[str, tuple[tuple[str, str, str], ...]] = {}
    fsa_at = {f.node: f for f in net.fsas}
    state_at = {(f.node, st.name): st for f in net.fsas for st in f.states}
    try:
        product = reachable_product(machines, limit)
    except TooManyCombinations as exc:
        where = located(net.node(top[0].node).span, net.origin)
        diags.warning(where, codes.FSA_PRODUCT_LIMIT,
                      f"network '{net.module}': its {len(top)} FSAs reach more than {limit} "
                      f"combinations of states (stopped at {exc.found}); one mode per FSA "
                      "state instead, whose task sets are an over-estimate (the other FSAs "
                      "run all their states' nodes)")
        return _per_fsa_modes(net, members, node_id, proc_of, activation, machines[0],
                              diags)
    index_of = {(f.node, st.name): st.index for f in top for st in f.states}
    order = sorted(range(len(product.combinations)), key=lambda i: tuple(
        index_of[(m.fsa, s)] for m, s in zip(machines, product.combinations[i], strict=True)))
    name_of: dict[int, str] = {}
    for i in order:
        combo = product.combinations[i]
        parts = [(m.fsa, s, state_at[(m.fsa, s)].label) for m, s in zip(machines, combo,
                                                                       strict=True)]
        mname = mode_names.fresh("__".join(f"{f}_{lab or s}" for f, s, lab in parts))
        name_of[i] = mname
        active = activation.active_in(
            (fsa_at[f], state_at[(f, s)]) for f, s, _ in parts)
        modes.append(_mode_of(members, node_id, mname, i == 0, active))
        origin[mname] = parts[0]
        states[mname] = tuple(parts)
    index = {c: i for i, c in enumerate(product.combinations)}
    slot = {m.fsa: k for k, m in enumerate(machines)}
    by_name = {v: k for k, v in name_of.items()}

    def joint(src: str, moves: Sequence[Transition]) -> str | None:
        combo = list(product.combinations[by_name[src]])
        for t in moves:
            combo[slot[t.fsa]] = t.target
        j = index.get(tuple(combo))
        return name_of[j] if j is not None else None

    transitions, triggers = _transitions(
        net, node_id, proc_of,
        [(name_of[e.source], name_of[e.target], e.transition) for e in product.edges], diags,
        joint)
    switch: dict[str, dict[str, dict[str, str]]] = {m.fsa: {} for m in machines}
    for e in product.edges:
        t = e.transition
        switch[t.fsa].setdefault(name_of[e.source], {})[t.target] = name_of[e.target]
    return FsaModes(tuple(modes), origin, states, transitions, "product", top[0].node,
                    triggers, switch)


def _transitions(net: Network, node_id: dict[str, str], proc_of: dict[str, str],
                 edges: Sequence[tuple[str, str, Transition]], diags: Diagnostics,
                 joint: Callable[[str, Sequence[Transition]], str | None] | None = None,
                 ) -> tuple[tuple[FsaTransition, ...], frozenset[str]]:
    """One :class:`FsaTransition` per edge (FSA move); ML411 (once per rule) for a trigger
    that is no node of the network: its transitions carry no port, so the model leaves
    them out. Several moves from one mode on one trigger (FSAs sharing it) are replaced
    in the model by the move of all of them, ``joint(mode, moves)``'s target, with warning
    ML412 once per network."""
    out: list[FsaTransition] = []
    used: set[str] = set()
    warned: set[tuple[str, str, str]] = set()
    by_event: dict[tuple[str, str], list[int]] = {}
    for src, dst, t in edges:
        if t.trigger in proc_of:
            used.add(t.trigger)
            by_event.setdefault((src, t.trigger), []).append(len(out))
            out.append(FsaTransition(src, dst, (t.fsa,), t.trigger, t.priority,
                                     proc_of[t.trigger], node_id[t.trigger]))
            continue
        key = (t.fsa, t.source, t.trigger)
        if key not in warned:
            warned.add(key)
            diags.warning(located(net.node(t.fsa).span, net.origin), codes.FSA_TRIGGER_NO_NODE,
                          f"network '{net.module}': FSA {t.fsa}, rule {t.priority} of state "
                          f"{t.source} (to {t.target}) is triggered by '{t.trigger}', which "
                          "is no node of the network; its mode transitions have no trigger "
                          "port and are left out of the model")
        out.append(FsaTransition(src, dst, (t.fsa,), t.trigger, t.priority, None, None,
                                 in_model=False))
    shared = [(ev, ix) for ev, ix in by_event.items() if len(ix) > 1]
    if shared and joint is not None:
        for (src, trig), ix in shared:
            moves = [edges[i][2] for i in ix]
            target = joint(src, moves)
            for i in ix:
                out[i] = replace(out[i], in_model=False)
            if target is not None:
                out.append(FsaTransition(src, target, tuple(m.fsa for m in moves), trig,
                                         moves[0].priority, proc_of[trig], node_id[trig]))
        (src, trig), ix = shared[0]
        diags.warning(located(net.node(edges[ix[0]][2].fsa).span, net.origin),
                      codes.FSA_SHARED_TRIGGER,
                      f"network '{net.module}': {len(shared)} mode(s) have a trigger that "
                      f"moves several FSAs (e.g. '{trig}' in mode {src}); the model has "
                      "their move together (the FSAs evaluate it in the same cycle), the "
                      "single moves (when they evaluate it in different cycles) are only "
                      "in the .map.json: a mode has one target per event")
    return tuple(out), frozenset(used)


def _per_fsa_modes(net: Network, members: dict[str, tuple[str, ...]],
                   node_id: dict[str, str], proc_of: dict[str, str], activation: Activation,
                   first: Machine, diags: Diagnostics) -> FsaModes:
    """The fallback: one mode per state of every FSA (top-level and nested), the other
    FSAs unconstrained; transitions only between the first top-level FSA's modes (the
    one whose states the run follows)."""
    mode_names = Namer()
    modes: list[Mode] = []
    origin: dict[str, tuple[str, str, str]] = {}
    for fsa in net.fsas:
        for st in fsa.states:
            mname = mode_names.fresh(f"{fsa.node}_{st.label or st.name}")
            initial = fsa.node == first.fsa and st.name == first.start
            modes.append(_mode_of(members, node_id, mname, initial,
                                  activation.active(fsa, st)))
            origin[mname] = (fsa.node, st.name, st.label)
    of_state = {s: m for m, (f, s, _) in origin.items() if f == first.fsa}
    edges = [(of_state[t.source], of_state[t.target], t) for t in first.transitions
             if t.source in of_state and t.target in of_state]
    transitions, triggers = _transitions(net, node_id, proc_of, edges, diags)
    # the run follows the first FSA's states through each state's own mode (no switch table)
    return FsaModes(tuple(modes), origin, {m: (o,) for m, o in origin.items()}, transitions,
                    "per-fsa", first.fsa, triggers, {})

