"""Expansion of a loaded mission into per-robot networks, as MissionLab's compiler does.

Three steps (FORMATS.md §4-§6):

1. :func:`find_robots` walks the mission root (its last free-standing agent) down
   through groups to the robot binding points (instances of a ``defRBP`` class).
2. :func:`duplicate` walks the tree from the root, parents before children. At each
   agent that *sets* a pushed-up parameter (a ``%name`` item with a constant or a
   ``{^...}`` value), every direct sub-agent with more than one user is replaced, for
   this agent only, by a complete deep copy with fresh anonymous names.
3. :class:`Emitter` walks each robot from its binding points, depth first and in
   order, emitting each agent the first time it is reached (so a sub-tree reached
   twice is shared, with the pushed-up values of its first path). Pushed-up values
   are resolved along the instantiation path; the candidate closest to the root wins.
"""

from __future__ import annotations

from dataclasses import dataclass

from metah_py import codes
from metah_py.diagnostics import Diagnostics

from . import ast
from .world import Entry, Inst, Rule, Unresolved, World


@dataclass(frozen=True, slots=True)
class Robot:
    """A robot of the mission: its module name, its robot-class call and its BPs."""

    name: str
    bp: Inst
    call: Inst
    members: tuple[Inst, ...]


def children(inst: Inst) -> list[Inst]:
    """The direct sub-agents of ``inst`` (members, agent-valued inputs, rule triggers)."""
    out: list[Inst] = []
    for e in inst.entries:
        v = e.value
        if isinstance(v, Inst):
            out.append(v)
        elif isinstance(v, Rule):
            out.append(v.group)
    return out


def sets_pushed(inst: Inst) -> bool:
    """Whether the agent sets a pushed-up parameter (the duplication trigger)."""
    return any(e.pushed and isinstance(e.value, ast.Const) for e in inst.entries)


def find_robots(world: World, root: Inst, diags: Diagnostics) -> list[Robot]:
    """The robots under the mission root, in written order."""
    robots: list[Robot] = []
    seen: set[int] = set()

    def walk(inst: Inst) -> None:
        if inst.uid in seen:
            return
        seen.add(inst.uid)
        if inst.kind in ("bp", "call"):
            cls = world.class_of(inst)
            if cls is not None and cls.kind == "rbp":
                robots.append(_robot(world, inst, diags))
            return
        if inst.kind == "group":
            for c in children(inst):
                walk(c)

    walk(root)
    return [r for r in robots if r.call is not r.bp]


def _robot(world: World, bp: Inst, diags: Diagnostics) -> Robot:
    call = bound_device(bp)
    if call is None:
        diags.error(bp.span, codes.CDL_UNBOUND_BP,
                    f"robot binding point '{bp.label}' is not bound to a robot")
        return Robot(bp.name, bp, bp, ())
    members: list[Inst] = []

    def flatten(inst: Inst) -> None:
        if inst.kind == "group":
            for c in children(inst):
                flatten(c)
        else:
            members.append(inst)

    for e in call.entries:
        if isinstance(e.value, Inst):
            flatten(e.value)
    name = call.label if not call.label.startswith("$") else call.name
    return Robot(name, bp, call, tuple(members))


def bound_device(bp: Inst) -> Inst | None:
    for e in bp.entries:
        if e.name == "bound_to" and isinstance(e.value, Inst):
            return e.value
    return None


# --- step 2: sub-tree duplication ----------------------------------------------------


class Duplicator:
    """The sub-tree duplication rule (FORMATS.md §5), applied once from the root."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.users: dict[int, int] = {}
        for inst in world.all_insts:
            for c in children(inst):
                self.users[c.uid] = self.users.get(c.uid, 0) + 1

    def run(self, root: Inst) -> None:
        seen: set[int] = set()
        stack = [root]
        while stack:
            inst = stack.pop()
            if inst.uid in seen:
                continue
            seen.add(inst.uid)
            if sets_pushed(inst):
                for e in inst.entries:
                    self._maybe_copy(e)
            stack.extend(reversed(children(inst)))

    def _maybe_copy(self, e: Entry) -> None:
        v = e.value
        target = v.group if isinstance(v, Rule) else v
        if not isinstance(target, Inst) or self.users.get(target.uid, 0) <= 1:
            return
        self.users[target.uid] -= 1
        dup = self.copy(target)
        self.users[dup.uid] = 1
        if isinstance(v, Rule):
            e.value = Rule(dup, v.state, v.desc, v.span)
        else:
            e.value = dup

    def copy(self, inst: Inst) -> Inst:
        """A complete deep copy (a tree copy) with fresh anonymous names.

        A reference back into the sub-tree being copied (an instantiation cycle) keeps
        pointing at the original, so the emitter still sees and reports the cycle.
        """
        active: set[int] = set()

        def rec(node: Inst) -> Inst:
            if node.uid in active:
                return node
            active.add(node.uid)
            w = self.world
            dup = w.new_inst(node.kind, None, node.cls_name, node.ctx, node.desc, node.span)
            dup.cls = node.cls
            dup.label = node.label if not node.label.startswith("$") else dup.name
            for e in node.entries:
                v = e.value
                nv: ast.Const | Inst | Rule | Unresolved | None = v
                if isinstance(v, Inst):
                    nv = rec(v)
                    self.users[nv.uid] = self.users.get(nv.uid, 0) + 1
                elif isinstance(v, Rule):
                    g = rec(v.group)
                    self.users[g.uid] = self.users.get(g.uid, 0) + 1
                    nv = Rule(g, v.state, v.desc, v.span)
                dup.entries.append(Entry(e.name, e.index, nv, e.desc, e.span))
            active.discard(node.uid)
            return dup

        return rec(inst)
