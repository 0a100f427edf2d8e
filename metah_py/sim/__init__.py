"""The 2-D robot simulator on MissionLab's own worlds (overlay files).

- :mod:`.overlay` reads ``*.ovl`` files (every entry kind of the shared corpus),
- :mod:`.config` reads the robot/world TOML (``metah-robot/1``),
- :mod:`.world` is the deterministic, time-driven simulator,
- :mod:`.device` is the robot device node functions use (``ctx.device("robot")``).

``docs/robot.md`` describes all of it.
"""

from __future__ import annotations

from pathlib import Path

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.sim.config import RobotConfig, load_robot
from metah_py.sim.overlay import Overlay, read_overlay
from metah_py.sim.world import Simulator

__all__ = ["RobotConfig", "Simulator", "build_simulator", "load_world", "start_pose"]


def start_pose(overlay: Overlay, cfg: RobotConfig, diags: Diagnostics
               ) -> tuple[float, float, float] | None:
    """Where the robot starts: ``[start] x/y``, else ``[start] place``, else the
    overlay's ``StartPlace``, else the origin of the overlay's frame."""
    st = cfg.start
    if st.x is not None and st.y is not None:
        return (st.x, st.y, st.heading)
    if st.place is not None:
        p = overlay.place(st.place)
        if p is None:
            known = ", ".join(sorted({q.bare_name for q in overlay.places})) or "none"
            diags.error(Span(cfg.path, 1, 1), codes.ROBOT_NO_PLACE,
                        f"[start] place '{st.place}' is not a place of {overlay.path} "
                        f"(places: {known})")
            return None
        return (p.x, p.y, st.heading)
    sp = overlay.start_place
    if sp is not None:
        return (sp.x, sp.y, st.heading)
    return (0.0, 0.0, st.heading)


def load_world(world: Path, robot: Path | None, diags: Diagnostics
               ) -> tuple[Overlay, RobotConfig] | None:
    """Read an overlay and a robot TOML (default robot when ``robot`` is None)."""
    overlay = read_overlay(world, diags)
    cfg = RobotConfig() if robot is None else load_robot(robot, diags)
    if overlay is None or cfg is None or diags.has_errors:
        return None
    return overlay, cfg


def build_simulator(overlay: Overlay, cfg: RobotConfig, diags: Diagnostics,
                    track_visibility: bool = False) -> Simulator | None:
    pose = start_pose(overlay, cfg, diags)
    if pose is None:
        return None
    return Simulator(overlay, cfg, pose, track_visibility=track_visibility)
