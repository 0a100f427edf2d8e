"""A tiny, ordered intermediate form of a Graphviz graph, and its rendering.

Generators build a :class:`Graph` (nodes, edges, nested clusters, each with an attribute
dict) and render it through a template of ``generators/graphviz/``. Identifiers and
labels stay plain ``str`` until the template environment quotes them
(:mod:`metah_py.generate.templates`), so no model text reaches DOT unescaped.

:func:`run_dot` renders DOT text to SVG or PNG with the ``dot`` program.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from metah_py.generate.templates import dot_environment

__all__ = ["Cluster", "DotError", "Edge", "Graph", "Node", "dot_program", "render_graph",
           "render_images",
           "run_dot"]

Attrs = dict[str, str | int | None]
"""Attribute values: ``str`` (quoted), ``int``, :class:`~metah_py.generate.templates.HtmlLabel`
(constant HTML-like labels) or ``None`` (left out)."""


@dataclass(slots=True)
class Node:
    id: str
    attrs: Attrs = field(default_factory=dict)


@dataclass(slots=True)
class Edge:
    src: str
    dst: str
    attrs: Attrs = field(default_factory=dict)


@dataclass(slots=True)
class Cluster:
    id: str
    """Without the ``cluster`` prefix; :attr:`dot_id` adds it (Graphviz draws a box only
    for subgraphs whose name starts with ``cluster``)."""
    attrs: Attrs = field(default_factory=dict)
    nodes: list[Node] = field(default_factory=list)
    clusters: list[Cluster] = field(default_factory=list)

    @property
    def dot_id(self) -> str:
        return "cluster_" + self.id


@dataclass(slots=True)
class Graph:
    name: str
    comment: list[str] = field(default_factory=list)
    attrs: Attrs = field(default_factory=dict)
    node_defaults: Attrs = field(default_factory=dict)
    edge_defaults: Attrs = field(default_factory=dict)
    nodes: list[Node] = field(default_factory=list)
    clusters: list[Cluster] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)
    legend: Cluster | None = None
    legend_edges: list[Edge] = field(default_factory=list)


def render_graph(graph: Graph, template: str) -> str:
    """DOT text of ``graph`` through ``generators/graphviz/<template>``."""
    return dot_environment().get_template(template).render(g=graph)


class DotError(RuntimeError):
    """``dot`` failed on a generated graph (a bug: generated DOT must always render)."""


def dot_program() -> str | None:
    """Path of Graphviz's ``dot``, or ``None`` when it is not installed."""
    return shutil.which("dot")


def run_dot(text: str, fmt: str, program: str | None = None, timeout_s: float = 120) -> bytes:
    """Render DOT ``text`` with ``dot -T<fmt>``; raise :class:`DotError` on failure."""
    exe = program or dot_program()
    if exe is None:
        raise DotError("Graphviz 'dot' is not installed")
    try:
        proc = subprocess.run([exe, f"-T{fmt}"], input=text.encode("utf-8"),
                              capture_output=True, timeout=timeout_s, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise DotError(f"cannot run dot: {exc}") from exc
    if proc.returncode != 0:
        raise DotError(f"dot -T{fmt} failed: {proc.stderr.decode('utf-8', 'replace').strip()}")
    return proc.stdout


def render_images(views: dict[str, str], png: bool, program: str | None,
                  on_done: Callable[[str], None] | None = None) -> dict[str, str | bytes]:
    """The ``.dot`` texts plus their SVG (and PNG) renderings (``program`` = ``dot``).

    Graphviz runs in parallel (one ``dot`` process per core: the layout is the cost, and
    each is a separate process) and once per distinct text: views that are the same
    drawing (modes with the same processes and nodes) share one rendering. The result
    does not depend on the order the renderings finish in. ``on_done(name)`` is called
    (from this thread) as each view's images are ready."""
    files: dict[str, str | bytes] = dict(views)
    if program is None:
        return files
    fmts = ("svg", "png") if png else ("svg",)
    texts = list(dict.fromkeys(views.values()))
    workers = max(1, min(len(texts) * len(fmts), os.cpu_count() or 1))
    rendered: dict[tuple[str, str], bytes] = {}
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        futures = {(t, f): pool.submit(run_dot, t, f, program) for t in texts for f in fmts}
        for name, text in views.items():
            for fmt in fmts:
                key = (text, fmt)
                if key not in rendered:
                    rendered[key] = futures[key].result()  # raises DotError
            if on_done is not None:
                on_done(name)
    finally:  # a failure (or ^C) does not wait for the renderings still queued
        pool.shutdown(wait=True, cancel_futures=True)
    for name, text in views.items():
        stem = name[: -len(".dot")] if name.endswith(".dot") else name
        files[stem + ".svg"] = rendered[(text, "svg")].decode("utf-8")
        if png:
            files[stem + ".png"] = rendered[(text, "png")]
    return files
