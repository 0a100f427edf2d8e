"""The robot device: what node functions get from ``ctx.device("robot")``.

It couples the simulator to the runtime's clock: every call first reads ``clock()`` (ns
since the run's epoch; the runtime's clock in a real run, a virtual clock in a
lock-step run) and brings the world to that time, so a command issued late by a late
job reaches the wheels late. Calls are serialised by a lock (rate groups may run in
threads; with process isolation the runtime proxies device calls to the host that owns
this object, in order).

Besides sensors and actuators it keeps the mission's bookkeeping that the run reports:
FSA states visited, the final state, messages, alerts and the operator database.

Completion of a cyclic mission (``docs/robot.md``, "When a mission is complete"). A
mission whose top FSA (the one that drives the modes) reaches no state without rules
from its start state never ends in MissionLab: it patrols, tracks or waits forever. Such
a mission has *completed its cycle* when every state reachable from the start state
(following the rules' targets, whatever their triggers) has been entered, and then the
FSA has taken one more transition: that transition re-enters a state already visited,
so the run has closed a loop through the last new state and shown all of its
behaviour. A reachable state the world never triggers keeps the mission incomplete
(the honest answer: that part of the mission was not exercised).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from typing import Any

from metah_py.sim.world import SeenObject, Simulator, SonarReturn


def _state_id(st: Mapping[str, Any], index: int) -> str:
    """A state's identity: its name (labels may repeat: sound_demo_motivated has two
    states labelled State5), else its index."""
    return str(st.get("name") or index)


def mission_cycle(node_config: Mapping[str, Mapping[str, Any]]) -> dict[str, str] | None:
    """Names of the states reachable from the start state of the FSA that drives the
    modes (name -> label), when none of them is final (a cyclic mission); ``None`` when
    that FSA can
    reach a final state, or when there is no such FSA."""
    for cfg in node_config.values():
        fsa = cfg.get("fsa")
        if not isinstance(fsa, Mapping) or not fsa.get("drives_modes"):
            continue
        states = list(fsa.get("states", ()))
        start = int(fsa.get("start", 0))
        if not 0 <= start < len(states):
            return None
        seen, todo = {start}, [start]
        while todo:
            st = states[todo.pop()]
            rules = st.get("rules") or ()
            if not rules:
                return None  # a reachable final state: the mission can end
            for _, to in rules:
                if int(to) not in seen and 0 <= int(to) < len(states):
                    seen.add(int(to))
                    todo.append(int(to))
        return {_state_id(states[i], i): str(states[i].get("label") or _state_id(states[i], i))
                for i in sorted(seen)}
    return None


class RobotDevice:
    """One simulated robot, as a device of a run."""

    def __init__(self, sim: Simulator, clock: Callable[[], int],
                 cycle: Mapping[str, str] | None = None) -> None:
        """``cycle``: the states of a cyclic mission (:func:`mission_cycle`), to tell
        when it has completed its cycle."""
        self.sim = sim
        self.clock = clock
        self.lock = threading.Lock()
        self.radius = sim.radius
        self.classes = dict(sim.cfg.classes)
        self.states: list[tuple[int, str, str]] = []  # (t, fsa node, state label)
        self.current: dict[str, str] = {}
        self.final_state: tuple[int, str, str] | None = None
        self.halted: tuple[int, str] | None = None
        self.sent: list[tuple[int, str]] = []
        self._inbox_src = list(sim.cfg.messages)
        self._inbox: list[str] = []
        self.turret_deg = 0.0
        # the position estimate's frame (SETXYTHETA): the true pose at the reset and
        # the pose the robot was told it had then; None: the estimate is the true pose
        self.estimate: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
        self.calls = 0
        self.cycle = dict(cycle) if cycle is not None else None
        self._top_seen: set[str] = set()
        self._all_seen_at: int | None = None  # entries of the top FSA when all were seen
        self._top_entries = 0
        self.cycle_completed: tuple[int, str] | None = None

    def _now(self) -> int:
        t = self.clock()
        self.sim.advance_to(t)
        self.calls += 1
        return t

    # ------------------------------------------------------------------ constants
    # Methods, not attributes: node code reaches the device through a proxy that
    # forwards method calls (to the host process under process isolation).
    def robot_radius(self) -> float:
        return self.radius

    def object_classes(self) -> dict[str, tuple[str, ...]]:
        """MissionLab object classes -> overlay colours (robot TOML ``[classes]``)."""
        return dict(self.classes)

    # ------------------------------------------------------------------ sensors
    def sonar(self) -> tuple[SonarReturn, ...]:
        with self.lock:
            return self.sim.sonar(self._now())

    def position(self) -> tuple[float, float, float]:
        with self.lock:
            x, y, h = self.sim.position(self._now())
            return self._estimated(x, y, h)

    def _estimated(self, x: float, y: float, h: float) -> tuple[float, float, float]:
        """The dead-reckoned pose after a reset: the motion since the reset, rotated by
        the heading correction, added to the pose given at the reset (a rigid transform
        of the world frame, so the estimated heading and the estimated motion agree)."""
        if self.estimate is None:
            return (x, y, h)
        (tx, ty, th), (nx, ny, nh) = self.estimate
        rot = math.radians(nh - th)
        c, s = math.cos(rot), math.sin(rot)
        ex, ey = x - tx, y - ty
        return (nx + c * ex - s * ey, ny + s * ex + c * ey,
                (h + nh - th + 180.0) % 360.0 - 180.0)

    def vision(self, max_range: float) -> tuple[SeenObject, ...]:
        with self.lock:
            return self.sim.vision(self._now(), max_range)

    # ------------------------------------------------------------------ actuators
    def drive(self, vx: float, vy: float, stamp: int | None = None,
              sonar: int | None = None) -> None:
        """Command the base; ``stamp``: the newest sensor read behind the command;
        ``sonar``: the sonar sweep behind its obstacle-avoidance term."""
        with self.lock:
            self.sim.command(self._now(), vx, vy, stamp, sonar)

    def turret(self, deg: float) -> None:
        with self.lock:
            self._now()
            self.turret_deg = deg

    def pickup(self, ident: int) -> bool:
        with self.lock:
            return self.sim.pickup(self._now(), ident)

    def drop(self, basket: int | None) -> bool:
        with self.lock:
            return self.sim.drop(self._now(), basket)

    def mark(self, ident: int, colour: str) -> bool:
        with self.lock:
            return self.sim.mark(self._now(), ident, colour)

    def set_estimate(self, x: float, y: float, heading_deg: float) -> None:
        with self.lock:
            self.estimate = (self.sim.position(self._now()), (x, y, heading_deg))
            self.sim.event("estimate", x=x, y=y, heading=heading_deg)

    # ------------------------------------------------------------------ mission
    def note(self, kind: str, **data: Any) -> None:
        with self.lock:
            self._now()
            self.sim.event(kind, **data)

    def halt(self, reason: str) -> None:
        with self.lock:
            t = self._now()
            if self.halted is None:
                self.halted = (t, reason)
                self.sim.command(t, 0.0, 0.0)
                self.sim.event("halt", reason=reason)

    def send(self, message: str) -> None:
        with self.lock:
            t = self._now()
            self.sent.append((t, message))
            self.sim.event("message", text=message)

    def inbox(self) -> list[str]:
        """Messages received so far (oldest first)."""
        with self.lock:
            t = self._now()
            while self._inbox_src and self._inbox_src[0].at_ns <= t:
                self._inbox.append(self._inbox_src.pop(0).text)
            return list(self._inbox)

    def db_get(self, key: str, default: object) -> object:
        with self.lock:
            self._now()
            return self.sim.database.get(key, default)

    def db_set(self, key: str, value: object) -> None:
        with self.lock:
            self._now()
            self.sim.database[key] = value

    def state_changed(self, fsa: str, label: str, final: bool, top: bool,
                      state: str | None = None) -> None:
        """An FSA entered a state (``final``: a state without rules; ``top``: the FSA that
        drives the modes, whose final state ends the mission; ``state``: the state's
        name, unique where labels may not be, default the label)."""
        with self.lock:
            t = self._now()
            self.states.append((t, fsa, label))
            self.current[fsa] = label
            self.sim.event("state", fsa=fsa, state=label, final=final)
            if final and top and self.final_state is None:
                self.final_state = (t, fsa, label)
            if top and self.cycle is not None and self.cycle_completed is None:
                self._top_entries += 1
                self._top_seen.add(state or label)
                if self._all_seen_at is None:
                    if self.cycle.keys() <= self._top_seen:
                        self._all_seen_at = self._top_entries
                elif self._top_entries > self._all_seen_at:
                    self.cycle_completed = (t, label)
                    self.sim.event("cycle_completed", fsa=fsa, state=label)

    # ------------------------------------------------------------------ results
    def states_visited(self, fsa: str | None = None) -> list[str]:
        """Labels of the states entered, in order (of one FSA, default: the first that
        reported)."""
        if not self.states:
            return []
        which = fsa or self.states[0][1]
        return [lab for _, f, lab in self.states if f == which]

    def cycle_states(self) -> list[str] | None:
        """Labels of the reachable states of a cyclic mission (``None``: not cyclic)."""
        return sorted(self.cycle.values()) if self.cycle is not None else None

    def cycle_missing(self) -> list[str]:
        """Labels of the reachable states of a cyclic mission not entered yet."""
        cyc = self.cycle or {}
        return sorted(cyc[n] for n in cyc.keys() - self._top_seen)

    def finished(self) -> bool:
        return self.final_state is not None or self.halted is not None

    def complete(self) -> bool:
        """Final state reached, halted, or (a cyclic mission) its cycle completed."""
        return self.finished() or self.cycle_completed is not None

    def results(self) -> dict[str, Any]:
        """The per-robot results of a run (the ``metah run --world`` JSON contract)."""
        s = self.sim
        return {
            "name": s.cfg.name,
            "final_state_reached": self.final_state is not None,
            "final_state": self.final_state[2] if self.final_state else None,
            "halted": self.halted[1] if self.halted else None,
            "cyclic": self.cycle is not None,
            "cycle_states": self.cycle_states(),
            "cycle_completed": self.cycle_completed is not None,
            "cycle_completed_ns": self.cycle_completed[0] if self.cycle_completed else None,
            "completed": self.complete(),
            "collisions": s.collisions,
            "states_visited": self.states_visited(),
            "distance_m": round(s.distance, 6),
            "time_ns": s.t_ns,
            "pose": {"x": round(s.x, 6), "y": round(s.y, 6),
                     "heading_deg": round(math.degrees(s.theta), 6)},
            "messages_sent": [m for _, m in self.sent],
        }
