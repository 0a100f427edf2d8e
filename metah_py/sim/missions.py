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

from pathlib import Path

from metah_py.diagnostics import Diagnostics
from metah_py.sim.overlay import read_overlay

__all__ = ["DEFAULT_WORLD", "WORLDS", "corpus_missions", "pick_world"]

DEFAULT_WORLD = "demos/usability_demos-1997/Task0/World_A.ovl"

WORLDS: dict[str, str] = {
    # the Honda missions were written for the marc3f floor plan
    "demos/honda_demos/sound_demo.cdl": "demos/honda_demos/marc3f.ovl",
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
        return overlays / WORLDS[mission]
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
