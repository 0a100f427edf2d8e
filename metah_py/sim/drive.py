"""A model driving the simulated robot through a MissionLab world, on the runtime's clock
(``metah run MODEL.mh --world FILE.ovl``).

The runtime (:func:`metah_py.runtime.run`) executes the model as it would on the robot;
the simulator is its device ``"robot"``, brought to the time of every call, so a late
job is a late sensor read and a late command. This module composes the pieces and
computes what the run reports per robot: the mission (``final_state_reached``,
``states_visited``), the motion (``collisions``, ``distance_m``) and the reaction times
of the paper's Fig. 11 (obstacle entering sonar range -> avoid command at the wheels).
It returns data; the CLI prints and writes files.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.model import System
from metah_py.sim import build_simulator, load_world
from metah_py.sim.device import RobotDevice, mission_cycle
from metah_py.sim.world import Simulator

__all__ = ["DETECTION_PROCEDURES", "Reactions", "WorldRun", "detection_period",
           "load_node_config", "missing_implementations", "reactions", "runtime_config",
           "trajectory_json"]

DETECTION_PROCEDURES = ("DETECT_OBSTACLES",)
"""The sensor nodes of the obstacle-detection chain (paper Fig. 11, ``detect_obstacle``)."""

TRAJECTORY_SCHEMA = "metah-trajectory/1"


def load_node_config(model: Path, diags: Diagnostics) -> dict[str, dict[str, Any]]:
    """The per-node configuration ``mlab2mh translate`` wrote beside the model
    (``MODEL.map.json``, member ``node_config``); empty when there is no such file (a
    hand-written model names its implementations and needs no link table)."""
    path = model.with_suffix(".map.json")
    if not path.is_file():
        return {}
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        diags.error(Span(str(path), 1, 1), codes.WORLD_MAP,
                    f"cannot read the node configuration: {exc}")
        return {}
    cfg = doc.get("node_config", {}) if isinstance(doc, dict) else None
    if not isinstance(cfg, dict) or not all(isinstance(v, dict) for v in cfg.values()):
        diags.error(Span(str(path), 1, 1), codes.WORLD_MAP,
                    "'node_config' must map node names to tables")
        return {}
    return cfg


def missing_implementations(system: System, node_config: Mapping[str, Mapping[str, Any]],
                            model: Path, diags: Diagnostics) -> None:
    """A located error (ML601) for every node that has no implementation, naming its
    MissionLab procedure: a world run never runs a node as a silent no-op."""
    for p in system.processes:
        if p.nodes is None and not p.implementation:
            where = p.span if p.span.line else Span(str(model), 1, 1)
            diags.error(where, codes.BEHAVIOR_MISSING,
                        f"process {p.name} cannot run: it has no nodes and names no "
                        "implementation =>")
        for n in p.nodes or ():
            cfg = node_config.get(n.name) or {}
            if n.implementation or cfg.get("implementation"):
                continue
            proc = cfg.get("procedure")
            what = (f"MissionLab procedure {proc} is not in the behaviour library "
                    "(docs/robot.md, coverage)" if proc else
                    "the model names no implementation => for it")
            where = n.span if n.span.line else Span(str(model), 1, 1)
            diags.error(where, codes.BEHAVIOR_MISSING,
                        f"node {p.name}.{n.name} cannot run: {what}")


def runtime_config(system: System, node_config: Mapping[str, Mapping[str, Any]],
                   seed: int = 0) -> dict[str, dict[str, object]]:
    """``node -> config`` (the translator's keys) as the runtime's ``"process.node" ->
    config``, with the run's seed (the NOISE behaviours draw from it)."""
    out: dict[str, dict[str, object]] = {}
    for p in system.processes:
        for n in p.nodes or ():
            cfg = dict(node_config.get(n.name) or {})
            cfg.setdefault("seed", seed)
            out[f"{p.name}.{n.name}"] = cfg
    return out


def detection_period(system: System, node_config: Mapping[str, Mapping[str, Any]]
                     ) -> int | None:
    """The period of the obstacle-detection chain: the longest period of a process that
    runs a ``DETECT_OBSTACLES`` node (``None`` when the model has none)."""
    periods = [p.period_ns for p in system.processes for n in p.nodes or ()
               if (node_config.get(n.name) or {}).get("procedure") in DETECTION_PROCEDURES
               and p.period_ns is not None]
    return max(periods) if periods else None


@dataclass(frozen=True, slots=True)
class Reactions:
    """Reaction times (paper Fig. 11): for every shape that entered sonar range, the time
    until the first drive command whose avoidance term was computed from a sonar sweep
    made at or after that instant."""

    events: int
    """Shapes entering sonar range while a command could still follow."""
    answered: int
    times_ns: tuple[int, ...]
    """One per answered event, in event order."""
    unanswered: int
    """Events no such command followed (the run ended, or the FSA switched to a state
    without obstacle avoidance)."""
    unguarded: int
    """Shapes that entered range while the robot drove without obstacle avoidance."""
    bound_ns: int | None
    """2 x the detection chain's period (the paper's maximum reaction time)."""

    @property
    def max_ns(self) -> int | None:
        return max(self.times_ns) if self.times_ns else None

    @property
    def within_bound(self) -> bool | None:
        if self.bound_ns is None or not self.times_ns:
            return None
        return max(self.times_ns) <= self.bound_ns

    def to_json(self) -> dict[str, Any]:
        return {"events": self.events, "answered": self.answered,
                "unanswered": self.unanswered, "unguarded": self.unguarded,
                "max_ns": self.max_ns,
                "bound_ns": self.bound_ns, "within_bound": self.within_bound}


def reactions(sim: Simulator, period_ns: int | None) -> Reactions:
    """The reaction times of a run (the simulator must track visibility).

    An event counts when obstacle avoidance is running as the shape enters range: the
    last command before it carried a sonar stamp. A shape that enters while the FSA's
    state drives without avoidance (Stop, a wait, before the first command) is not a
    reaction the configuration promises; it is counted in ``unguarded``."""
    cmds = sim.commands
    end = cmds[-1][0] if cmds else 0
    times: list[int] = []
    unanswered = unguarded = events = 0
    j = 0
    for t_e, _ident in sorted(sim.entered):
        if t_e > end:
            continue  # entered after the last command of the run
        while j < len(cmds) and cmds[j][0] < t_e:
            j += 1
        if j == 0 or cmds[j - 1][4] is None:
            unguarded += 1
            continue
        events += 1
        k = j
        while k < len(cmds) and (cmds[k][4] is None or cmds[k][4] < t_e):  # type: ignore[operator]
            k += 1
        if k < len(cmds):
            times.append(cmds[k][0] - t_e)
        else:
            unanswered += 1
    return Reactions(events, len(times), tuple(times), unanswered, unguarded,
                     None if period_ns is None else 2 * period_ns)


@dataclass
class WorldRun:
    """A world prepared for a run: the simulator, its device, the node configuration."""

    sim: Simulator
    device: RobotDevice
    config: dict[str, dict[str, object]]
    detection_period_ns: int | None
    world: Path
    node_config: dict[str, dict[str, Any]]
    """The translator's per-node configuration (node name -> table)."""

    @classmethod
    def prepare(cls, system: System, model: Path, world: Path, robot: Path | None,
                diags: Diagnostics) -> WorldRun | None:
        node_config = load_node_config(model, diags)
        missing_implementations(system, node_config, model, diags)
        got = load_world(world, robot, diags)
        if got is None or diags.has_errors:
            return None
        sim = build_simulator(*got, diags, track_visibility=True)
        if sim is None:
            return None
        # the run's clock: use_clock()
        dev = RobotDevice(sim, lambda: 0, cycle=mission_cycle(node_config))
        return cls(sim, dev, runtime_config(system, node_config, got[1].seed),
                   detection_period(system, node_config), world, node_config)

    def use_clock(self, now: Any) -> None:
        """Drive the device from the run's clock (``now()``: ns since the epoch). A call
        forwarded from another OS process is served at the time the node made it."""
        from metah_py.runtime import current_call

        def clock() -> int:
            c = current_call()
            return c.time_ns if c is not None else int(now())

        self.device.clock = clock

    def tick(self, now: int) -> None:
        """Bring the world to ``now`` between jobs (the runtime's ``until`` hook), so the
        simulator's physics is not charged to the next node that calls the device."""
        with self.device.lock:
            self.sim.advance_to(now)

    def results(self) -> dict[str, Any]:
        """The per-robot JSON members (the ``metah run --world`` contract)."""
        r = self.device.results()
        r["reaction"] = reactions(self.sim, self.detection_period_ns).to_json()
        r["detection_period_ns"] = self.detection_period_ns
        return r

    def extra(self) -> dict[str, Any]:
        return {"world": str(self.world), "robots": [self.results()]}


def with_world(result: Any, wr: WorldRun) -> Any:
    """The run's result with the robot's results beside the timing results."""
    return replace(result, extra={**result.extra, **wr.extra()})


def trajectory_json(wr: WorldRun) -> dict[str, Any]:
    """Trajectory, events and commands of the run (``metah run --world --trajectory``)."""
    s = wr.sim
    return {
        "schema": TRAJECTORY_SCHEMA,
        "world": str(wr.world),
        "robot": s.cfg.name,
        "radius_m": s.radius,
        "trajectory": [{"t_ns": t, "x": round(x, 6), "y": round(y, 6),
                        "heading_deg": round(_deg(th), 6)} for t, x, y, th in s.trajectory],
        "events": [e.to_json() for e in s.events],
        "commands": [{"t_ns": t, "vx": round(vx, 6), "vy": round(vy, 6), "stamp_ns": st,
                      "sonar_ns": so} for t, vx, vy, st, so in s.commands],
        "sonar_hits": [{"t_ns": t, "x": round(x, 4), "y": round(y, 4)} for t, x, y in s.hits],
        "results": wr.results(),
    }


_TRACE_KINDS = ("state", "collision", "halt", "pickup", "drop", "alert", "message",
                "start_overlap", "start_marker", "cycle_completed")


def robot_trace_events(wr: WorldRun, pid: int) -> list[dict[str, Any]]:
    """The robot's track for the run's Chrome trace: its events (FSA states, collisions,
    halts, pick-ups ...) as instants on the same clock as the jobs, so timing and motion
    line up in Perfetto."""
    from metah_py.generate.chrome import us

    events: list[dict[str, Any]] = [
        {"name": "process_name", "ph": "M", "pid": pid, "tid": 0,
         "args": {"name": f"robot {wr.sim.cfg.name} in {wr.world.name}"}},
        {"name": "process_sort_index", "ph": "M", "pid": pid, "tid": 0,
         "args": {"sort_index": pid}},
        {"name": "thread_name", "ph": "M", "pid": pid, "tid": 1, "args": {"name": "events"}},
    ]
    for e in wr.sim.events:
        if e.kind not in _TRACE_KINDS:
            continue
        label = f"state {e.data.get('state')}" if e.kind == "state" else e.kind
        events.append({"name": label, "cat": e.kind, "ph": "i", "s": "t", "pid": pid,
                       "tid": 1, "ts": us(e.t_ns), "args": e.to_json()})
    return events


def render_robots(wr: WorldRun) -> str:
    """The text ``metah run --world`` prints after the timing table."""
    from metah_py.runtime.monitor import fmt_ns

    r = wr.results()
    lines = [f"Robot {r['name']} in {wr.world}:"]
    if r["final_state_reached"]:
        lines.append(f"  final state {r['final_state']} reached at "
                     f"{fmt_ns(wr.device.final_state[0] if wr.device.final_state else 0)}")
    elif r["halted"]:
        lines.append(f"  halted ({r['halted']})")
    elif wr.device.cycle_completed is not None:
        lines.append(f"  cycle completed at {fmt_ns(wr.device.cycle_completed[0])} (every "
                     f"one of the {len(r['cycle_states'])} reachable states entered, then "
                     "one more transition; the FSA has no final state)")
    elif r["cyclic"]:
        missing = wr.device.cycle_missing()
        lines.append("  cycle not completed (no final state; "
                     + (f"never entered: {', '.join(missing)})" if missing else
                        "no transition after the last new state)"))
    else:
        lines.append("  final state not reached")
    lines.append(f"  states visited: {' > '.join(r['states_visited']) or 'none'}")
    lines.append(f"  distance {r['distance_m']:.2f} m, collisions {r['collisions']}")
    rx = r["reaction"]
    if rx["bound_ns"] is not None:
        verdict = {True: "within", False: "EXCEEDS", None: "no event for"}[rx["within_bound"]]
        lines.append(f"  reaction (obstacle in sonar range -> avoid command): "
                     f"{rx['answered']} events, max {fmt_ns(rx['max_ns'])}, {verdict} "
                     f"2 x detection period = {fmt_ns(rx['bound_ns'])}"
                     + (f"; {rx['unanswered']} unanswered" if rx["unanswered"] else ""))
    return "\n".join(lines) + "\n"


def _deg(rad: float) -> float:
    import math

    return math.degrees(rad)
