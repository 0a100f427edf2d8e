"""The shared corpus' missions and the worlds they run in (``bench/bench_missions.py``,
``tests/robot``, ``docs/robot.md``, "Missions run in their worlds").

A mission's world is an overlay of its own overlay folder (the corpus keeps each file's
path from the MissionLab repository root, so ``cdl/demos/X/m.cdl`` goes with
``overlays/demos/X/*.ovl``): the one whose name shares a word with the mission's
(``sample_hospital.cdl`` -> ``hospital.ovl``), else the first, by name, other than
``Empty.ovl`` that has a ``StartPlace``, else the first other than ``Empty.ovl``,
else ``Empty.ovl``. Missions without an overlay folder run in the 1997 usability
study's ``Task0/World_A.ovl`` (a generic outdoor world with obstacles). ``WORLDS``
overrides the choice where a mission was written for a particular world.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from metah_py.diagnostics import Diagnostics
from metah_py.sim.config import DatabaseEvent
from metah_py.sim.overlay import read_overlay

__all__ = [
    "COMPLETE",
    "DEFAULT_WORLD",
    "MESSAGES",
    "SOUNDS",
    "WORLDS",
    "MissionRun",
    "Sound",
    "candidate_worlds",
    "corpus_missions",
    "final_states",
    "pick_world",
    "run_mission",
    "start_place",
]

DEFAULT_WORLD = "demos/usability_demos-1997/Task0/World_A.ovl"

WORLDS: dict[str, str] = {
    # "world" or "world@start place" (the place the robot starts at)
    # the MRL floor plan's own start place for the sentry (marc.ovl: SentryStartPlace)
    "demos/usability_demos-2000/Sentry.cdl":
        "demos/usability_demos-2000/marc.ovl@SentryStartPlace",
    # Georgia Tech's campus (centre of campus)
    "demos/usability_demos-2000/sample_coc.cdl": "demos/usability_demos-2000/gt_campus.ovl",
    # sound_demo patrols (10, 11) - (10, 10): in marc3f that is Rm 358, a room without a
    # door, walled off from the lab where marc3f's StartPlace is, and in ferdinand2 it is
    # inside the red object; the folder's Empty.ovl is the only world it can patrol in
    "demos/honda_demos/sound_demo.cdl": "demos/honda_demos/Empty.ovl",
    # the other Honda missions were written for the marc3f floor plan (the lab)
    "demos/honda_demos/sound_demo2.cdl": "demos/honda_demos/marc3f.ovl",
    "demos/honda_demos/sound_demo_motivated.cdl": "demos/honda_demos/marc3f.ovl",
}


_GENERIC = {"sample", "demo", "mission", "test", "example", "robot", "off", "on", "oa"}


def _words(stem: str) -> set[str]:
    import re

    return {w for w in re.split(r"[^a-z0-9]+", stem.lower()) if len(w) > 2} - _GENERIC


def corpus_missions(mlab: Path) -> list[str]:
    """Missions MissionLab compiles (``expected/INDEX.tsv`` rows ``ok``), relative to
    ``cdl/``, in index order, each once."""
    out: list[str] = []
    index = mlab / "expected" / "INDEX.tsv"
    for line in index.read_text(encoding="utf-8").splitlines()[1:]:
        cols = line.split("\t")
        if len(cols) > 6 and cols[6] == "ok" and cols[0] not in out:
            out.append(cols[0])
    return out


def pick_world(mlab: Path, mission: str) -> Path:
    """The overlay a corpus mission (path relative to ``cdl/``) runs in."""
    overlays = mlab / "overlays"
    if mission in WORLDS:
        return overlays / WORLDS[mission].partition("@")[0]
    folder = overlays / Path(mission).parent
    files = sorted(folder.glob("*.ovl")) if folder.is_dir() else []
    worlds = [f for f in files if f.name.lower() != "empty.ovl"]
    words = _words(Path(mission).stem)
    named = [f for f in worlds if words & _words(f.stem)]
    if named:
        return named[0]
    for f in worlds:
        ov = read_overlay(f, Diagnostics())
        if ov is not None and ov.start_place is not None:
            return f
    if worlds:
        return worlds[0]
    if files:
        return files[0]
    return overlays / DEFAULT_WORLD


MESSAGES: dict[str, tuple[tuple[float, str], ...]] = {
    # operator input a mission waits for (seconds, message): the robot TOML's [[messages]]
    "demos/mars2020_demos/benning-archives/robot-AB.cdl": ((5.0, "PROCEED MISSION"),),
}


@dataclass(frozen=True)
class Sound:
    """A sound the robot hears, as the Honda demos' sound localiser reports it: it writes
    the operator database (``sound_volume``, ``sound_direction_x/y``: the direction in
    the world frame) that ``DETECT_SOUND`` and ``SOUND`` read. Heard for ``length_s``
    seconds every ``every_s`` seconds from ``first_s`` on, silent in between."""

    first_s: float
    every_s: float
    length_s: float
    volume: float
    direction: tuple[float, float]

    def events(self, limit_ns: int) -> tuple[DatabaseEvent, ...]:
        out: list[DatabaseEvent] = []
        k = 0
        while True:
            at = int((self.first_s + k * self.every_s) * 1e9)
            if at > limit_ns:
                return tuple(out)
            out += [DatabaseEvent(at, "sound_direction_x", self.direction[0]),
                    DatabaseEvent(at, "sound_direction_y", self.direction[1]),
                    DatabaseEvent(at, "sound_volume", self.volume),
                    DatabaseEvent(at + int(self.length_s * 1e9), "sound_volume", 0.0)]
            k += 1


_HONDA_SOUND = Sound(first_s=30.0, every_s=45.0, length_s=2.0, volume=6.0,
                     direction=(0.0, 1.0))
SOUNDS: dict[str, Sound] = {
    # the sound demos patrol and go to look at a sound (volume thresholds 3.0-4.71)
    "demos/honda_demos/sound_demo.cdl": _HONDA_SOUND,
    "demos/honda_demos/sound_demo2.cdl": _HONDA_SOUND,
    "demos/honda_demos/sound_demo_motivated.cdl": _HONDA_SOUND,
}


def start_place(mission: str) -> str | None:
    """The start place ``WORLDS`` names for a mission (``None``: the world's
    ``StartPlace``)."""
    return WORLDS.get(mission, "").partition("@")[2] or None


def candidate_worlds(mlab: Path, mission: str) -> list[Path]:
    """The worlds a mission may run in: :func:`pick_world` first, then the other overlays
    of its folder (``Empty.ovl`` last)."""
    first = pick_world(mlab, mission)
    folder = mlab / "overlays" / Path(mission).parent
    files = sorted(folder.glob("*.ovl")) if folder.is_dir() else []
    rest = [f for f in files if f != first and f.name.lower() != "empty.ovl"]
    rest += [f for f in files if f != first and f.name.lower() == "empty.ovl"]
    return [first, *rest]


def final_states(node_config: dict[str, dict[str, Any]]) -> list[str] | None:
    """Labels of the final states (no rules) of the FSA that drives the modes; ``None``
    when the mission has no such FSA."""
    for cfg in node_config.values():
        fsa = cfg.get("fsa")
        if isinstance(fsa, dict) and fsa.get("drives_modes"):
            return [str(st.get("label")) for st in fsa.get("states", ()) if not st.get("rules")]
    return None


COMPLETE = ("final", "halted", "cycle completed")
"""The ends of a :class:`MissionRun` that count as a mission run to completion."""


@dataclass(frozen=True)
class MissionRun:
    """One mission driven in one world by the virtual-time executor."""

    mission: str
    world: str
    end: str
    """``final`` (final FSA state), ``halted``, ``cycle completed`` (a cyclic FSA: every
    reachable state entered, then one more transition; ``RobotDevice``), ``time limit``,
    ``cycle not completed`` (a cyclic FSA at the limit), ``not run: ...`` (a procedure
    the library lacks)."""
    states: tuple[str, ...]
    misses: int | None
    collisions: int
    time_ns: int
    distance_m: float
    reaction_max_ns: int | None
    reaction_bound_ns: int | None
    steps: int
    wall_s: float


def run_mission(mlab: Path, mission: str, profile: Any, index: Any, limit_ns: int,
                world: Path | None = None, other_limit_ns: int | None = None
                ) -> list[MissionRun]:
    """Translate a corpus mission (``profile``: a parsed timing profile; ``index``: the
    library's procedure index) and drive it in its worlds until its final state: each
    candidate world in turn (:func:`candidate_worlds`) until one reaches it, or, for a
    mission without a final state, until it completes its cycle. One :class:`MissionRun`
    per world tried."""
    import time

    from metah_py.sim import build_simulator, load_world
    from metah_py.sim.device import RobotDevice, mission_cycle
    from metah_py.sim.drive import detection_period, reactions
    from metah_py.sim.lockstep import ExecutorError, VirtualExecutor
    from metah_py.translate.emit import Options
    from metah_py.translate.pipeline import load_networks, translate_all

    d = Diagnostics()
    nets = load_networks(mlab / "cdl" / mission, mlab / "library", d)
    trs = translate_all(nets, profile, index, Options(), d) if nets else []
    if not trs:
        return [MissionRun(mission, "-", "translation failed", (), None, 0, 0, 0.0, None,
                           None, 0, 0.0)]
    tr = trs[0]
    cycle = mission_cycle(tr.node_config)
    worlds = [world] if world is not None else candidate_worlds(mlab, mission)
    out: list[MissionRun] = []
    rel_root = mlab / "overlays"
    for k, w in enumerate(worlds):
        limit = limit_ns if k == 0 or other_limit_ns is None else other_limit_ns
        wd = Diagnostics()
        got = load_world(w, None, wd)
        place = start_place(mission) if k == 0 and world is None else None
        if got is not None and (place is not None or mission in MESSAGES
                                or mission in SOUNDS):
            from dataclasses import replace

            from metah_py.sim.config import Message

            cfg = got[1]
            if place is not None:
                cfg = replace(cfg, start=replace(cfg.start, place=place))
            if mission in MESSAGES:
                cfg = replace(cfg, messages=tuple(Message(int(at * 1e9), text)
                                                  for at, text in MESSAGES[mission]))
            if mission in SOUNDS:
                cfg = replace(cfg, database_events=tuple(sorted(
                    cfg.database_events + SOUNDS[mission].events(limit),
                    key=lambda e: e.at_ns)))
            got = (got[0], cfg)
        sim = build_simulator(*got, wd, track_visibility=True) if got is not None else None
        assert sim is not None, [x.render() for x in wd.errors]
        clock = [0]
        dev = RobotDevice(sim, lambda c=clock: c[0], cycle=cycle)  # type: ignore[misc]
        name = str(w.relative_to(rel_root)) if w.is_relative_to(rel_root) else str(w)
        try:
            ex = VirtualExecutor(tr.system, tr.node_config, {"robot": dev}, clock=clock)
        except ExecutorError as exc:
            missing = sorted({str(c.get("procedure")) for c in tr.node_config.values()
                              if not c.get("implementation")})
            out.append(MissionRun(mission, name, "not run: no " + ", ".join(missing)
                                  if missing else f"not run: {exc}", (), None, 0, 0, 0.0,
                                  None, None, 0, 0.0))
            return out
        t0 = time.perf_counter()
        misses: int | None
        try:
            res = ex.run(limit, stop=dev.complete)
            misses = res.misses
            end = ("final" if dev.final_state is not None else
                   "halted" if dev.halted is not None else
                   "cycle completed" if dev.cycle_completed is not None else
                   "cycle not completed" if cycle is not None else "time limit")
        except ExecutorError as exc:
            end, misses = f"failed: {exc}"[:120], None
        wall = time.perf_counter() - t0
        r = dev.results()
        rx = reactions(sim, detection_period(tr.system, tr.node_config))
        out.append(MissionRun(mission, name, end, tuple(r["states_visited"]), misses,
                              r["collisions"], sim.t_ns, r["distance_m"], rx.max_ns,
                              rx.bound_ns, sim.steps, wall))
        if end in COMPLETE:
            break
    return out
