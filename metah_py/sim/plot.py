"""An SVG picture of a world run (``metah run --world --plot FILE.svg``): the world
(obstacles, objects in their colours, walls, rooms, named places), the robot's path
coloured by FSA state, the sonar hits, collisions and the start and end poses.

Rendered to a string (the CLI writes it); deterministic: the same run gives the same
bytes. The view is the part of the world around the path (path and sonar hits plus a
margin), so a run in a large overlay stays readable; shapes outside it are left out.
"""

from __future__ import annotations

import math
from html import escape

from metah_py.sim.world import Simulator

__all__ = ["render_svg"]

PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")
MARGIN_M = 3.0
WIDTH_PX = 900

_COLOURS = {"darkseagreen": "#8fbc8f", "lightblue": "#add8e6", "light_blue": "#add8e6"}


def _colour(name: str) -> str:
    c = name.strip().lower().replace(" ", "")
    return _COLOURS.get(c, c if c.isalpha() or c.startswith("#") else "gray")


def _f(v: float) -> str:
    return f"{v:.3f}".rstrip("0").rstrip(".") or "0"


def _state_spans(sim: Simulator) -> list[tuple[int, str]]:
    """(time, state label) of the top FSA's state changes, in order."""
    out: list[tuple[int, str]] = []
    fsa: str | None = None
    for e in sim.events:
        if e.kind != "state":
            continue
        fsa = fsa or str(e.data.get("fsa"))
        if e.data.get("fsa") == fsa:
            out.append((e.t_ns, str(e.data.get("state"))))
    return out


def render_svg(sim: Simulator, title: str = "") -> str:
    """The SVG document of the run so far."""
    traj = [(t, x, y) for t, x, y, _ in sim.trajectory]
    pts = [(x, y) for _, x, y in traj] + [(x, y) for _, x, y in sim.hits]
    xs = [p[0] for p in pts] or [0.0]
    ys = [p[1] for p in pts] or [0.0]
    x0, x1 = min(xs) - MARGIN_M, max(xs) + MARGIN_M
    y0, y1 = min(ys) - MARGIN_M, max(ys) + MARGIN_M
    w, h = x1 - x0, y1 - y0
    scale = WIDTH_PX / w
    hpx = max(200, int(h * scale))
    stroke = 1.5 / scale

    def inside(x: float, y: float, r: float = 0.0) -> bool:
        return x0 - r <= x <= x1 + r and y0 - r <= y <= y1 + r

    out: list[str] = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH_PX}" height="{hpx}" '
        f'viewBox="0 0 {WIDTH_PX} {hpx}" font-family="sans-serif" font-size="12">',
        f"<title>{escape(title or 'metah run --world')}</title>",
        '<rect width="100%" height="100%" fill="white"/>',
        # world frame: metres, y up
        f'<g transform="translate(0,{hpx}) scale({_f(scale)},{_f(-scale)}) '
        f'translate({_f(-x0)},{_f(-y0)})">',
    ]
    ov = sim.overlay
    out.append('<g fill="#555" stroke="none">')
    for o in ov.obstacles:
        if inside(o.x, o.y, o.radius):
            out.append(f'<circle cx="{_f(o.x)}" cy="{_f(o.y)}" r="{_f(o.radius)}"/>')
    out.append("</g>")
    for ob in sim.objects.values():
        if inside(ob.x, ob.y, ob.radius):
            fill = _colour(ob.colour)
            extra = ' fill-opacity="0.4"' if ob.kind == "container" else ""
            dash = "" if ob.present else f' stroke-dasharray="{_f(stroke * 3)}"'
            out.append(f'<circle cx="{_f(ob.x)}" cy="{_f(ob.y)}" r="{_f(ob.radius)}" '
                       f'fill="{escape(fill)}"{extra} stroke="black" '
                       f'stroke-width="{_f(stroke)}"{dash}/>')
    for kind, lines, colour in (("wall", ov.walls, "black"), ("boundary", ov.boundaries,
                                                              "#999"),
                                ("room", ov.rooms, "#bbb")):
        for pl in lines:
            if not any(inside(x, y) for x, y in pl.points):
                continue
            closed = kind == "room"
            p = " ".join(f"{_f(x)},{_f(y)}" for x, y in pl.points)
            tag = "polygon" if closed else "polyline"
            out.append(f'<{tag} points="{p}" fill="none" stroke="{colour}" '
                       f'stroke-width="{_f(stroke * 2)}"/>')
    # sonar hits
    out.append('<g fill="#737373" fill-opacity="0.35">')
    r_hit = 1.2 / scale
    for _, x, y in sim.hits:
        out.append(f'<circle cx="{_f(x)}" cy="{_f(y)}" r="{_f(r_hit)}"/>')
    out.append("</g>")
    # path, coloured by state
    spans = _state_spans(sim)
    labels: list[str] = []
    for _, lab in spans:
        if lab not in labels:
            labels.append(lab)
    colour_of = {lab: PALETTE[i % len(PALETTE)] for i, lab in enumerate(labels)}

    def state_at(t: int) -> str | None:
        cur = None
        for ts, lab in spans:
            if ts > t:
                break
            cur = lab
        return cur

    run: list[tuple[float, float]] = []
    cur_state = state_at(traj[0][0]) if traj else None
    segments: list[tuple[str | None, list[tuple[float, float]]]] = []
    for t, x, y in traj:
        s = state_at(t)
        if s != cur_state and run:
            segments.append((cur_state, [*run, (x, y)]))
            run = []
        cur_state = s
        run.append((x, y))
    if run:
        segments.append((cur_state, run))
    for s, seg in segments:
        colour = colour_of.get(s or "", "#333")
        p = " ".join(f"{_f(x)},{_f(y)}" for x, y in seg)
        out.append(f'<polyline points="{p}" fill="none" stroke="{colour}" '
                   f'stroke-width="{_f(stroke * 2.5)}" stroke-linejoin="round"/>')
    # start, end, collisions
    if traj:
        sx, sy = traj[0][1], traj[0][2]
        out.append(f'<circle cx="{_f(sx)}" cy="{_f(sy)}" r="{_f(sim.radius)}" fill="none" '
                   f'stroke="green" stroke-width="{_f(stroke * 2)}"/>')
    ex, ey = sim.x, sim.y
    hx, hy = ex + sim.radius * math.cos(sim.theta), ey + sim.radius * math.sin(sim.theta)
    out.append(f'<circle cx="{_f(ex)}" cy="{_f(ey)}" r="{_f(sim.radius)}" fill="#9ecae1" '
               f'stroke="black" stroke-width="{_f(stroke)}"/>')
    out.append(f'<line x1="{_f(ex)}" y1="{_f(ey)}" x2="{_f(hx)}" y2="{_f(hy)}" '
               f'stroke="black" stroke-width="{_f(stroke * 1.5)}"/>')
    d = 0.25
    for e in sim.events:
        if e.kind == "collision":
            cx, cy = float(e.data.get("x", 0.0)), float(e.data.get("y", 0.0))
            out.append(f'<path d="M{_f(cx - d)},{_f(cy - d)}L{_f(cx + d)},{_f(cy + d)}'
                       f'M{_f(cx - d)},{_f(cy + d)}L{_f(cx + d)},{_f(cy - d)}" '
                       f'stroke="red" stroke-width="{_f(stroke * 2)}"/>')
    out.append("</g>")
    # labels in pixel space (text is not mirrored)

    def px(x: float, y: float) -> tuple[float, float]:
        return ((x - x0) * scale, hpx - (y - y0) * scale)

    for place in ov.places:
        if inside(place.x, place.y):
            X, Y = px(place.x, place.y)
            out.append(f'<path d="M{_f(X - 4)},{_f(Y)}h8M{_f(X)},{_f(Y - 4)}v8" '
                       f'stroke="#333"/>')
            out.append(f'<text x="{_f(X + 5)}" y="{_f(Y - 5)}" fill="#333">'
                       f"{escape(place.bare_name)}</text>")
    # legend
    items: list[tuple[str, str]] = [(colour_of[lab], lab) for lab in labels]
    items += [("#737373", "sonar hits"), ("red", "collision")]
    for i, (colour, lab) in enumerate(items):
        out.append(f'<rect x="10" y="{10 + 16 * i}" width="12" height="12" '
                   f'fill="{colour}"/>')
        out.append(f'<text x="28" y="{20 + 16 * i}">{escape(lab)}</text>')
    bar = _nice(w / 5)
    out.append(f'<path d="M10,{hpx - 12}h{_f(bar * scale)}" stroke="black" '
               f'stroke-width="2"/>')
    out.append(f'<text x="10" y="{hpx - 16}">{_f(bar)} m</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _nice(v: float) -> float:
    """A round length near ``v`` for the scale bar."""
    if v <= 0:
        return 1.0
    e = 10 ** math.floor(math.log10(v))
    for m in (1, 2, 5, 10):
        if m * e >= v:
            return float(m * e)
    return float(10 * e)
