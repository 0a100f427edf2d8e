"""Emission of one robot's network (FORMATS.md §5-§7).

The emitter walks the robot from its binding points, depth first and in written
order, and emits each primitive agent, bound binding point and FSA the first time it
is reached. Groups, robots and robot binding points are transparent. A node's links
are its written arguments in written order (list inputs repeat), then the class's
unwritten inputs in class order; this is the order MissionLab writes. Pushed-up values
are resolved along the instantiation path, and the candidate closest to the root wins
(FORMATS.md §4).
"""

from __future__ import annotations

from metah_py import codes
from metah_py.diagnostics import Diagnostics
from metah_py.translate.network import (
    Fsa,
    FsaRule,
    FsaState,
    Link,
    NetNode,
    Network,
    Procedure,
    ProcInput,
    Source,
)

from . import ast
from .expand import Robot, bound_device
from .world import ClassDef, Entry, Inst, Rule, Unresolved, Value, World

_FSA_SECTIONS = ("once", "header", "body")


class Emitter:
    """Builds the :class:`Network` of one robot."""

    def __init__(self, world: World, robot: Robot, arch: str, others: tuple[str, ...],
                 diags: Diagnostics) -> None:
        self.world = world
        self.robot = robot
        self.arch = arch
        self.others = others
        self.diags = diags
        self.emitted: dict[int, str | None] = {}
        self.order: list[NetNode] = []
        self.links: dict[str, list[Link]] = {}
        self.fsas: list[Fsa] = []
        self.procs: list[Procedure] = []
        self.names: dict[str, int] = {}
        self.reported: set[tuple[int, str]] = set()
        self.broken: set[int] = set()  # groups with an unresolved member (already reported)

    # -- entry point -------------------------------------------------------------------
    def network(self) -> Network:
        base = [self.robot.bp, self.robot.call]
        for m in self.robot.members:
            self.visit(m, base)
        links = tuple(lk for n in self.order for lk in self.links.get(n.name, ()))
        return Network(
            module=self.robot.name,
            nodes=tuple(self.order),
            links=links,
            fsas=tuple(self.fsas),
            modules=self.others,
            procedures=tuple(self.procs),
            origin=self.robot.bp.span,
        )

    # -- helpers -----------------------------------------------------------------------
    def error(self, inst: Inst, code: codes.Code, msg: str) -> None:
        key = (inst.uid, code.code + msg)
        if key in self.reported:
            return
        self.reported.add(key)
        self.diags.error(inst.span, code, msg)

    def node_name(self, inst: Inst) -> str:
        name = inst.name
        owner = self.names.get(name)
        if owner is not None and owner != inst.uid:
            name = self.world.fresh()
        self.names[name] = inst.uid
        return name

    def add_node(self, inst: Inst, proc: str, desc: str | None) -> str:
        name = self.node_name(inst)
        self.emitted[inst.uid] = name
        self.order.append(NetNode(name, proc, desc, inst.span))
        self.links[name] = []
        return name

    def cls(self, inst: Inst) -> ClassDef | None:
        c = self.world.class_of(inst)
        if c is None:
            self.error(inst, codes.CDL_UNKNOWN_NAME, f"unknown agent class '{inst.cls_name}'")
            return None
        return self.world.arch_class(c, self.arch)

    def is_void(self, inst: Inst) -> bool:
        """Whether the agent has no output: actuators, output BPs, robots (or all void)."""
        if inst.kind == "group":
            return all(self.is_void(m) for m in members(inst))
        c = self.world.class_of(inst)
        if c is None:
            return False
        if c.kind in ("actuator", "obp", "rbp", "robot"):
            return True
        return self.world.arch_class(c, self.arch).out == "void"

    # -- traversal ---------------------------------------------------------------------
    def visit(self, inst: Inst, path: list[Inst]) -> str | None:
        """Emit ``inst`` (once) and return the node name that provides its output."""
        if inst.uid in self.emitted:
            return self.emitted[inst.uid]
        if any(p is inst for p in path):
            self.error(inst, codes.CDL_CYCLE, f"agent '{inst.label}' reaches itself")
            return None
        if inst.kind == "group":
            return self.group(inst, path)
        if is_bp(self.world, inst):
            return self.bp(inst, path)
        cls = self.cls(inst)
        if cls is None:
            self.emitted[inst.uid] = None
            return None
        if cls.kind in ("rbp", "robot"):
            self.error(inst, codes.CDL_NOT_AGENT, f"robot '{inst.label}' used as an agent")
            return None
        if (cls.style or "").lower() == "fsastyle":
            return self.fsa(inst, cls, path)
        name = self.add_node(inst, cls.name, inst.desc)
        self.inputs(name, inst, cls, [*path, inst])
        return name

    def group(self, inst: Inst, path: list[Inst]) -> str | None:
        """Visit every member; the group stands for its single (non-void) member."""
        for e in inst.entries:
            if isinstance(e.value, Unresolved):
                self.diags.error(e.value.span, e.value.code, e.value.message)
                self.broken.add(inst.uid)
        ms = members(inst)
        sub = [*path, inst]
        names = [(m, self.visit(m, sub)) for m in ms]
        if len(names) == 1:
            result = names[0][1]
        else:
            live = [n for m, n in names if not self.is_void(m)]
            result = live[0] if len(live) == 1 else None
        self.emitted[inst.uid] = result
        return result

    def group_source(self, inst: Inst, path: list[Inst]) -> str | None:
        name = self.visit(inst, path)
        if name is None and inst.kind == "group" and inst.uid not in self.broken:
            self.error(inst, codes.CDL_GROUP_SOURCE,
                       f"group '{inst.label}' used as a source has no single non-void member")
        return name

    def bp(self, inst: Inst, path: list[Inst]) -> str | None:
        """A bound BP: one node named after the BP, with its device's class and inputs."""
        device = bound_device(inst)
        if device is None:
            device = self.robot_device(inst)
        if device is None:
            self.error(inst, codes.CDL_UNBOUND_BP,
                       f"binding point '{inst.label}' ({inst.cls_name}) is not bound to a "
                       "device and the robot class has no device for it")
            self.emitted[inst.uid] = None
            return None
        cls = self.cls(device)
        if cls is None:
            self.emitted[inst.uid] = None
            return None
        name = self.add_node(inst, cls.name, inst.desc)
        self.inputs(name, device, cls, [*path, inst, device])
        return name

    def robot_device(self, bp: Inst) -> Inst | None:
        """A device for an unbound BP, from the robot class's slots (``defRobot``)."""
        rcls = self.world.class_of(self.robot.call)
        if rcls is None:
            return None
        rcls = self.world.arch_class(rcls, self.arch)
        for slot in rcls.slots:
            dcls = self.world.find_class(slot.cls, self.arch)
            if dcls is not None and dcls.binds == bp.cls_name:
                dev = Inst(-2 - bp.uid, "call", slot.slot, slot.cls, bp.ctx, None, bp.span)
                dev.cls = dcls
                return dev
        return None

    # -- inputs ------------------------------------------------------------------------
    def inputs(self, name: str, holder: Inst, cls: ClassDef, path: list[Inst]) -> None:
        """Links in written argument order, then unwritten inputs in class order."""
        params = {p.name: p for p in cls.params}
        given: set[str] = set()
        for e in holder.entries:
            if e.name is None or e.name.startswith("%") or e.name == "bound_to":
                continue
            if e.name not in params:
                self.diags.warning(e.span, codes.CDL_UNKNOWN_INPUT,
                                   f"'{e.name}' is no input of {cls.name}; ignored")
                continue
            p = params[e.name]
            if not p.is_list and e.name in given:
                continue
            given.add(e.name)
            self.link(name, p, e.value, holder, path)
        for p in cls.params:
            if p.name not in given and not p.is_list:
                self.missing(name, p, holder, path)

    def missing(self, name: str, p: ast.ParamDecl, holder: Inst, path: list[Inst]) -> None:
        """An unwritten input: the class default, else the pushed-up parameter of its name.

        cfgedit writes every input, so this only serves hand-written CDL and devices
        bound through a robot class's slot. The library spells out ``input = {^}``
        wherever it wants a pushed-up value, so the default comes first.
        """
        found = resolve(p.name, path) if p.default is None else None
        if p.default is not None:
            self.links[name].append(Link(name, p.name, Source(const=p.default)))
        elif found is not None:
            self.link(name, p, found[0], holder, path[: found[1] + 1])
        else:
            self.error(holder, codes.CDL_UNCONNECTED,
                       f"input '{p.name}' of '{holder.label}' ({holder.cls_name}) is not "
                       "connected")

    def link(self, name: str, p: ast.ParamDecl, value: Value, holder: Inst,
             path: list[Inst]) -> None:
        src = self.source(p, value, holder, path)
        if src is not None:
            self.links[name].append(Link(name, p.name, src))

    def source(self, p: ast.ParamDecl, value: Value, holder: Inst,
               path: list[Inst]) -> Source | None:
        """The link source for one written value (constant, ``{^...}`` or agent)."""
        if isinstance(value, ast.Const):
            if not value.is_up:
                return Source(const=value.text)
            found = resolve(value.up_name(p.name), path)
            if found is None:
                if p.default is not None:
                    return Source(const=p.default)
                self.error(holder, codes.CDL_UNRESOLVED_PARAM,
                           f"pushed-up parameter '%{value.up_name(p.name)}' of input "
                           f"'{p.name}' has no value on the instantiation path")
                return None
            return self.source(p, found[0], holder, path[: found[1] + 1])
        if isinstance(value, Inst):
            n = self.group_source(value, path)
            return Source(node=n) if n is not None else None
        if isinstance(value, Unresolved):
            self.diags.error(value.span, value.code, value.message)
            return None
        if isinstance(value, Rule):
            self.error(holder, codes.CDL_NOT_AGENT, f"rule used as input '{p.name}'")
            return None
        if p.default is not None:
            return Source(const=p.default)
        self.error(holder, codes.CDL_UNCONNECTED,
                   f"input '{p.name}' of '{holder.label}' ({holder.cls_name}) is not connected")
        return None

    # -- FSAs --------------------------------------------------------------------------
    def fsa(self, inst: Inst, cls: ClassDef, path: list[Inst]) -> str | None:
        """An FSA node, its generated procedure and its state / rule table (§6)."""
        name = self.add_node(inst, "", inst.desc)
        proc = f"{name}_proc"
        self.order[-1] = NetNode(name, proc, inst.desc, inst.span)
        sub = [*path, inst]
        states: list[Entry] = [e for e in inst.entries if e.name == "society"]
        rules: list[Entry] = [e for e in inst.entries if e.name == "rules"]
        state_names: dict[str, str] = {}
        for e in states:
            idx = e.index or ""
            state_names[idx] = idx if not idx.startswith("$") else self.world.fresh()
        if not any(i.lower() == "start" for i in state_names):
            self.error(inst, codes.CDL_FSA_NO_START,
                       f"FSA '{inst.label}' has no Start state")
        fsa_rules: list[FsaRule] = []
        trig_of: dict[str, list[str]] = {}
        prio: dict[str, int] = {}
        for e in rules:
            r = e.value
            if not isinstance(r, Rule):
                self.diags.error(e.span, codes.CDL_STATEMENT,
                                 "an FSA rule must be 'if [ ... ] goto STATE'")
                continue
            src_state = e.index or ""
            if src_state not in state_names or r.state not in state_names:
                bad = r.state if r.state not in state_names else src_state
                self.diags.error(e.span, codes.CDL_FSA_BAD_STATE,
                                 f"FSA rule names unknown state '{bad}'")
                continue
            trig = self.group_source(r.group, sub)
            if trig is None:
                continue
            self.links[name].append(Link(name, "triggers", Source(node=trig)))
            frm, to = state_names[src_state], state_names[r.state]
            pr = prio.get(frm, 0)
            prio[frm] = pr + 1
            fsa_rules.append(FsaRule(frm, to, trig, len(fsa_rules), pr))
            trig_of.setdefault(frm, []).append(trig)
        fsa_states: list[FsaState] = []
        for k, e in enumerate(states):
            beh = e.value
            if isinstance(beh, Unresolved):
                self.diags.error(beh.span, beh.code, beh.message)
                continue
            if not isinstance(beh, Inst):
                self.diags.error(e.span, codes.CDL_NOT_AGENT, "FSA state needs an agent")
                continue
            src = self.group_source(beh, sub)
            if src is None:
                continue
            self.links[name].append(Link(name, "society", Source(node=src)))
            sname = state_names[e.index or ""]
            fsa_states.append(FsaState(k, sname, e.desc or "", task_name(beh), src,
                                       tuple(trig_of.get(sname, ()))))
        self.fsas.append(Fsa(name, proc, inst.desc, tuple(s.behaviour for s in fsa_states),
                             tuple(r.trigger for r in fsa_rules), tuple(fsa_states),
                             tuple(fsa_rules)))
        out = cls.out if cls.out != "displacement" else "Vector"
        self.procs.append(Procedure(
            proc, "nprocedure", out,
            (ProcInput("society", out, True), ProcInput("triggers", "boolean", True)),
            _FSA_SECTIONS,
        ))
        return name


def is_bp(world: World, inst: Inst) -> bool:
    """A binding point: an ``instBP``, or an inline call of a binding-point class."""
    if inst.kind == "bp":
        return True
    if inst.kind != "call":
        return False
    c = world.class_of(inst)
    return c is not None and c.kind in ("ibp", "obp", "rbp")


def members(inst: Inst) -> list[Inst]:
    """The member agents of a group (its items that are agents, not ``name = value``)."""
    return [e.value for e in inst.entries if e.name is None and isinstance(e.value, Inst)]


def task_name(inst: Inst) -> str:
    """The ``task_names`` entry of a state: the agent the state's group stands for."""
    cur = inst
    while cur.kind == "group" and cur.label.startswith("$"):
        ms = members(cur)
        if len(ms) != 1:
            break
        cur = ms[0]
    return cur.label if not cur.label.startswith("$") else cur.name


def resolve(name: str, path: list[Inst]) -> tuple[Value, int] | None:
    """Resolve pushed-up parameter ``name`` along ``path`` (root first).

    Walks from the primitive towards the root. ``%p = {^TYPE %q}`` renames the
    parameter for the levels above; every concrete value (a constant or an agent) is a
    candidate, and the one closest to the root wins (FORMATS.md §4).
    """
    key = name.lstrip("%")
    best: tuple[Value, int] | None = None
    for k in range(len(path) - 1, -1, -1):
        rename: str | None = None
        for e in path[k].entries:
            if e.name is None or e.name.lstrip("%") != key or not e.name.startswith("%"):
                continue
            v = e.value
            if isinstance(v, ast.Const) and v.is_up:
                rename = v.up_name(key)
            elif v is not None:
                best = (v, k)
        if rename is not None:
            key = rename
    return best
