"""The loaded CDL world: symbol tables, classes and agent instances (FORMATS.md §3, §9).

Loading follows MissionLab's order: the preload symbols, then every library file
(``default.gen``, ``default.<ARCH>``..., ``agents.gen``, ``agents.<ARCH>``...), then the
mission. Plain names live in the *free* scope or in an architecture scope (selected by
``bindArch`` or a ``[ARCH]`` qualifier); ``$`` names are private to their file.

Agent instances (:class:`Inst`) are mutable graph nodes: the expansion step rewires
them when it duplicates shared sub-trees, so they never leave this package.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from metah_py import codes
from metah_py.diagnostics import NO_SPAN, Diagnostics, Span

from . import ast

FREE = "free"
ARCHES = ("AuRA", "AuRA.urban", "AuRA.naval", "UGV")
_FREE_TYPES = ("void", "expression", "member", "UTM", "boolean", "commands",
               "number", "string", "direction", "location")
_ARCH_TYPES = ("int", "char", "short", "long", "float", "double", "unsigned", "signed", "string")

# Class keywords (compared case-insensitively) -> class kind.
CLASS_KW = {
    "defagent": "agent",
    "defop": "op",
    "defibp": "ibp",
    "defobp": "obp",
    "defrbp": "rbp",
    "defsensor": "sensor",
    "defactuator": "actuator",
    "defrobot": "robot",
}
INST_KW = {"instbp": "bp", "instgroup": "group", "instagent": "agent"}


@dataclass(frozen=True, slots=True)
class ClassDef:
    """A class: primitive agent, coordinator, binding point, device or robot."""

    kind: str
    arch: str | None
    name: str
    binds: str | None
    out: str
    style: str | None
    desc: str | None
    params: tuple[ast.ParamDecl, ...]
    slots: tuple[ast.SlotDecl, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Ctx:
    """Where a name was written: its file (for ``$`` names) and the architecture scope."""

    file: int
    arch: str


class Inst:
    """One agent instance: a group, a class call or a binding point (mutable graph node)."""

    __slots__ = (
        "cls",
        "cls_name",
        "ctx",
        "desc",
        "entries",
        "kind",
        "label",
        "name",
        "span",
        "uid",
    )

    def __init__(self, uid: int, kind: str, name: str, cls_name: str, ctx: Ctx,
                 desc: str | None, span: Span) -> None:
        self.uid = uid
        self.kind = kind  # "group" | "call" | "bp"
        self.name = name  # node name: inline name, instance name or $AN_n
        self.label = name  # name as the user wrote it (for FSA task names)
        self.cls_name = cls_name
        self.cls: ClassDef | None = None
        self.ctx = ctx
        self.desc = desc
        self.span = span
        self.entries: list[Entry] = []

    def __repr__(self) -> str:
        return f"Inst({self.kind} {self.name} {self.cls_name})"


@dataclass(slots=True)
class Rule:
    """``if [ trigger-group ] goto state``: the value of a ``rules[S]`` entry."""

    group: Inst
    state: str
    desc: str | None
    span: Span


@dataclass(frozen=True, slots=True)
class Unresolved:
    """A reference that did not resolve; reported only if the expansion reaches it."""

    name: str
    code: codes.Code
    message: str
    span: Span


Value = ast.Const | Inst | Rule | Unresolved | None


@dataclass(slots=True)
class Entry:
    """One item of a group or call: a member agent (``name`` None) or ``name[index] = value``."""

    name: str | None
    index: str | None
    value: Value
    desc: str | None = None
    span: Span = NO_SPAN

    @property
    def pushed(self) -> bool:
        return self.name is not None and self.name.startswith("%")


@dataclass(slots=True)
class _Pending:
    """A by-name reference awaiting resolution once every file is loaded."""

    entry: Entry
    name: str
    ctx: Ctx
    span: Span


@dataclass
class World:
    """Every symbol of one load (library + mission), and the anonymous-name counter."""

    diags: Diagnostics
    classes: dict[str, dict[str, ClassDef]] = field(default_factory=dict)
    insts: dict[str, dict[str, Inst]] = field(default_factory=dict)
    private: list[dict[str, Inst]] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    roots: list[list[Inst]] = field(default_factory=list)  # per file: free-standing agents
    root_arch: list[str] = field(default_factory=list)  # per file: arch at its end
    all_insts: list[Inst] = field(default_factory=list)
    counter: int = 0
    pending: list[_Pending] = field(default_factory=list)

    def __post_init__(self) -> None:
        for scope in (FREE, *ARCHES):
            self.classes.setdefault(scope, {})
            self.insts.setdefault(scope, {})
        for name in ("True", "False"):
            self.classes[FREE][name] = ClassDef("agent", None, name, None, "boolean", None,
                                                None, (), (), NO_SPAN)

    # -- naming ------------------------------------------------------------------------
    def fresh(self) -> str:
        self.counter += 1
        return f"$AN_{self.counter}"

    def new_inst(self, kind: str, name: str | None, cls_name: str, ctx: Ctx,
                 desc: str | None, span: Span) -> Inst:
        label = name or ""
        if name is None or name.startswith("$"):
            name = self.fresh()
        inst = Inst(len(self.all_insts), kind, name, cls_name, ctx, desc, span)
        inst.label = label or name
        self.all_insts.append(inst)
        return inst

    # -- class lookup ------------------------------------------------------------------
    def find_class(self, name: str, arch: str) -> ClassDef | None:
        if arch != FREE:
            c = self.classes.get(arch, {}).get(name)
            if c is not None:
                return c
        return self.classes[FREE].get(name)

    def arch_class(self, cls: ClassDef, arch: str) -> ClassDef:
        """The architecture's implementation of a generic class (FORMATS.md §3)."""
        if cls.arch is not None or arch == FREE:
            return cls
        scope = self.classes.get(arch, {})
        for c in scope.values():
            if c.binds == cls.name and c.kind == cls.kind:
                return c
        same = scope.get(cls.name)
        return same if same is not None else cls

    # -- loading -----------------------------------------------------------------------
    def load_file(self, f: ast.CdlFile) -> int:
        """Add one file's declarations and agents; returns the file number."""
        fid = len(self.files)
        self.files.append(f.path)
        self.private.append({})
        self.roots.append([])
        arch = FREE
        for s in f.stmts:
            if isinstance(s, ast.Decl):
                arch = self._decl(s, arch)
            elif isinstance(s, ast.InstDecl):
                self._inst_decl(s, Ctx(fid, arch))
            elif s.agent.kind == "ref":
                self.diags.error(s.span, codes.CDL_STATEMENT,
                                 f"stray name '{s.agent.name}' (expected a statement)")
            else:
                self.roots[fid].append(self._agent(s.agent, Ctx(fid, arch), None))
        self.root_arch.append(arch)
        return fid

    def _decl(self, s: ast.Decl, arch: str) -> str:
        kw = s.kw.lower()
        words = [w for w in s.words if not w.startswith("|")]
        descs = [w[1:-1] for w in s.words if w.startswith("|")]
        if kw == "bindarch":
            if len(words) != 1:
                self.diags.error(s.span, codes.CDL_STATEMENT, "bindArch needs one name")
                return arch
            name = words[0]
            if name != FREE and name not in self.classes:
                self.diags.error(s.span, codes.CDL_UNKNOWN_NAME,
                                 f"unknown architecture '{name}'")
                return arch
            return name
        if kw == "deftype":
            return arch
        kind = CLASS_KW.get(kw)
        if kind is None:
            self.diags.error(s.span, codes.CDL_STATEMENT,
                             f"unknown CDL statement '{s.kw}'")
            return arch
        binds = None
        if len(words) >= 2 and words[0].lower() == "binds":
            binds = words[1]
            words = words[2:]
        style = None
        if kind == "op" and len(words) >= 3:
            style = words[-1]
            words = words[:-1]
        if kind in ("rbp", "robot", "actuator") and len(words) == 1:
            out, name = "void", words[0]
        elif len(words) == 2:
            out, name = words
        else:
            self.diags.error(s.span, codes.CDL_STATEMENT,
                             f"malformed {s.kw} declaration")
            return arch
        params = tuple(p for p in (s.params or ()) if isinstance(p, ast.ParamDecl))
        slots = tuple(p for p in (s.params or ()) if isinstance(p, ast.SlotDecl))
        scope = s.arch or (arch if arch != FREE else None)
        if scope is not None and scope not in self.classes:
            self.diags.error(s.span, codes.CDL_UNKNOWN_NAME,
                             f"unknown architecture '{scope}'")
            return arch
        cdef = ClassDef(kind, scope, name, binds, out, style,
                        descs[0] if descs else None, params, slots, s.span)
        self.classes[scope or FREE][name] = cdef
        return arch

    def _register(self, name: str, inst: Inst, ctx: Ctx) -> None:
        if name.startswith("$"):
            self.private[ctx.file][name] = inst
        else:
            self.insts[ctx.arch][name] = inst

    def _inst_decl(self, s: ast.InstDecl, ctx: Ctx) -> None:
        kind = INST_KW.get(s.kw.lower())
        if kind is None:
            self.diags.error(s.span, codes.CDL_STATEMENT,
                             f"unknown CDL statement '{s.kw}'")
            return
        v = s.value
        if kind == "group" and v.kind != "group":
            self.diags.error(s.span, codes.CDL_STATEMENT, "instGroup needs a [ ... ] group")
            return
        if kind != "group" and v.kind != "call":
            self.diags.error(s.span, codes.CDL_STATEMENT, f"{s.kw} needs CLASS( ... )")
            return
        inst = self.new_inst("bp" if kind == "bp" else v.kind, s.name, v.name, ctx,
                             s.desc if kind == "bp" else (s.desc or v.desc), s.span)
        self._fill(inst, v, ctx)
        self._register(s.name, inst, ctx)

    def _agent(self, a: ast.Agent, ctx: Ctx, entry: Entry | None) -> Inst:
        """Lower an agent expression; a reference becomes a pending entry value."""
        if a.kind == "ref":
            # Placeholder; the caller's entry is patched after loading.
            assert entry is not None
            self.pending.append(_Pending(entry, a.name, ctx, a.span))
            return _PLACEHOLDER
        name = a.inlines[-1] if a.inlines else None
        inst = self.new_inst(a.kind, name, a.name, ctx, a.desc, a.span)
        if a.inlines:
            inst.label = a.inlines[0]
        self._fill(inst, a, ctx)
        for n in a.inlines:
            self._register(n, inst, ctx)
        return inst

    def _fill(self, inst: Inst, a: ast.Agent, ctx: Ctx) -> None:
        for it in a.items:
            if isinstance(it, ast.Agent):
                e = Entry(None, None, None, it.desc, it.span)
                e.value = self._agent(it, ctx, e)
                inst.entries.append(e)
                continue
            e = Entry(it.name, it.index, None, it.desc, it.span)
            v = it.value
            if isinstance(v, ast.Agent):
                e.value = self._agent(v, ctx, e)
            elif isinstance(v, ast.IfGoto):
                g = self.new_inst("group", None, "", ctx, v.desc, v.span)
                self._fill(g, ast.Agent((), "group", "", v.items, v.desc, v.span), ctx)
                e.value = Rule(g, v.state, v.desc, v.span)
            else:
                e.value = v
            inst.entries.append(e)

    def resolve_pending(self) -> None:
        """Resolve every by-name reference (after all files of a stage are loaded)."""
        for p in self.pending:
            p.entry.value = self.lookup(p.name, p.ctx, p.span)
        self.pending.clear()

    def lookup(self, name: str, ctx: Ctx, span: Span) -> Inst | Unresolved:
        """Resolve a name: ``$`` names in the file, plain names arch-first then free."""
        if name.startswith("$"):
            found = self.private[ctx.file].get(name)
            if found is not None:
                return found
            return Unresolved(name, codes.CDL_UNKNOWN_NAME,
                              f"unknown private name '{name}'", span)
        for scope in ((ctx.arch, FREE) if ctx.arch != FREE else (FREE,)):
            hit = self.insts[scope].get(name)
            if hit is not None:
                return hit
        cls = self.find_class(name, ctx.arch)
        if cls is not None:
            inst = self.new_inst("call", None, name, ctx, None, span)
            inst.cls = cls
            return inst
        if any(("$" + name) in table for table in self.private):
            return Unresolved(name, codes.CDL_PRIVATE_NAME,
                              f"unknown name '{name}': the library defines only the private "
                              f"'${name}', which other files cannot use", span)
        return Unresolved(name, codes.CDL_UNKNOWN_NAME,
                          f"unknown agent, assemblage or class '{name}'", span)

    def check_file(self, fid: int) -> None:
        """Report every unresolved name and unknown class written in file ``fid``.

        MissionLab resolves names while it parses, so a bad name anywhere in the
        mission is an error, reachable or not. (Library files are only checked where
        the expansion reaches them.)
        """
        for inst in self.all_insts:
            if inst.ctx.file != fid:
                continue
            if inst.kind != "group" and self.class_of(inst) is None:
                self.diags.error(inst.span, codes.CDL_UNKNOWN_NAME,
                                 f"unknown agent class '{inst.cls_name}'")
            for e in inst.entries:
                v = e.value
                if isinstance(v, Unresolved):
                    self.diags.error(v.span, v.code, v.message)

    def class_of(self, inst: Inst) -> ClassDef | None:
        """The class of a call / BP instance (looked up once, in the instance's scope)."""
        if inst.cls is None and inst.kind != "group":
            inst.cls = self.find_class(inst.cls_name, inst.ctx.arch)
        return inst.cls


_PLACEHOLDER = Inst(-1, "group", "<pending>", "", Ctx(-1, FREE), None, NO_SPAN)
