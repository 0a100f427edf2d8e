"""The robot device: what node functions get from ``ctx.device("robot")``.

It couples the simulator to the runtime's clock: every call first reads ``clock()`` (ns
since the run's epoch; the runtime's clock in a real run, a virtual clock in a
lock-step run) and brings the world to that time, so a command issued late by a late
job reaches the wheels late. Calls are serialised by a lock (rate groups may run in
threads; with process isolation the runtime proxies device calls to the host that owns
this object, in order).

Besides sensors and actuators it keeps the mission's bookkeeping that the run reports:
FSA states visited, the final state, messages, alerts and the operator database.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

from metah_py.sim.world import SeenObject, Simulator, SonarReturn


class RobotDevice:
    """One simulated robot, as a device of a run."""

    def __init__(self, sim: Simulator, clock: Callable[[], int]) -> None:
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
        self.estimate = (0.0, 0.0, 0.0)  # offset of the position estimate (SETXYTHETA)
        self.calls = 0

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
            dx, dy, dh = self.estimate
            return (x + dx, y + dy, (h + dh + 180.0) % 360.0 - 180.0)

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
            tx, ty, th = self.sim.position(self._now())
            self.estimate = (x - tx, y - ty, heading_deg - th)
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

    def state_changed(self, fsa: str, label: str, final: bool, top: bool) -> None:
        """An FSA entered a state (``final``: a state without rules; ``top``: the FSA that
        drives the modes, whose final state ends the mission)."""
        with self.lock:
            t = self._now()
            self.states.append((t, fsa, label))
            self.current[fsa] = label
            self.sim.event("state", fsa=fsa, state=label, final=final)
            if final and top and self.final_state is None:
                self.final_state = (t, fsa, label)

    # ------------------------------------------------------------------ results
    def states_visited(self, fsa: str | None = None) -> list[str]:
        """Labels of the states entered, in order (of one FSA, default: the first that
        reported)."""
        if not self.states:
            return []
        which = fsa or self.states[0][1]
        return [lab for _, f, lab in self.states if f == which]

    def finished(self) -> bool:
        return self.final_state is not None or self.halted is not None

    def results(self) -> dict[str, Any]:
        """The per-robot results of a run (the ``metah run --world`` JSON contract)."""
        s = self.sim
        return {
            "name": s.cfg.name,
            "final_state_reached": self.final_state is not None,
            "final_state": self.final_state[2] if self.final_state else None,
            "halted": self.halted[1] if self.halted else None,
            "collisions": s.collisions,
            "states_visited": self.states_visited(),
            "distance_m": round(s.distance, 6),
            "time_ns": s.t_ns,
            "pose": {"x": round(s.x, 6), "y": round(s.y, 6),
                     "heading_deg": round(math.degrees(s.theta), 6)},
            "messages_sent": [m for _, m in self.sent],
        }
