"""The FSA node: MissionLab's finite-state coordinator (FORMATS.md §6).

Configuration (``ctx.config["fsa"]``, written by ``mlab2mh translate`` from the network's
recovered FSA)::

    {"start": 0, "drives_modes": true,
     "states": [{"name": "Start", "label": "Start", "behaviour": "AN_1347",
                 "mode": "AN_3163_Start", "rules": [["AN_1353", 1]]}, ...]}

Each cycle (job) the FSA outputs the current state's behaviour (``society[current]``),
then evaluates the current state's rules in their written order: the first true trigger
gives the next state. So the new state's behaviour takes effect one cycle later. A state
without rules is final.

The FSA that ``drives_modes`` (the first top-level FSA of the robot) asks the runtime for
the mode of its new state (``ctx.request_mode``): only that state's nodes run in it
(``docs/mlab2mh.md``, Modes). Until the runtime has switched (``ctx.mode`` is the new
state's mode), the FSA outputs the new behaviour if it is already available and the zero
vector otherwise, and does not evaluate the new state's rules (their triggers may not run
yet). Other FSAs (sub-FSAs, a camera FSA) run in every mode of their parent and never
request modes.

When the robot device is present, state changes are reported to it (``states_visited``,
``final_state_reached`` in the run's results).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from metah_py.behaviors.node import BehaviorError, Ctx, activation_state, publish
from metah_py.behaviors.values import ZERO, Vec, as_bool, as_vec


def _value(ctx: Ctx, src: str) -> object:
    if src in ctx.local:
        return ctx.local[src]
    return ctx.inputs.get(src)


def _config(ctx: Ctx) -> Mapping[str, Any]:
    cfg = ctx.config.get("fsa")
    if not isinstance(cfg, Mapping) or not isinstance(cfg.get("states"), list):
        raise BehaviorError(f"FSA node {ctx.node}: its configuration has no 'fsa' states "
                            "(translate the mission with mlab2mh translate)")
    return cfg


def _report(ctx: Ctx, cfg: Mapping[str, Any], index: int) -> None:
    try:
        dev: Any = ctx.device("robot")
    except KeyError:
        return
    st = cfg["states"][index]
    dev.state_changed(ctx.node, st.get("label") or st.get("name"), not st.get("rules"),
                      bool(cfg.get("drives_modes")), state=str(st.get("name") or index))


def fsa(ctx: Ctx) -> None:
    """Node function of every generated FSA procedure (``<fsa>_proc``)."""
    cfg = _config(ctx)
    states = cfg["states"]
    drives = bool(cfg.get("drives_modes"))
    act = activation_state(ctx)
    if "cur" not in act:
        act["cur"] = int(cfg.get("start", 0))
        _report(ctx, cfg, act["cur"])
    cur: int = act["cur"]
    state = states[cur]
    mode = state.get("mode")
    waiting = drives and mode is not None and ctx.mode is not None and ctx.mode != mode
    behaviour = _value(ctx, state["behaviour"])
    out: Vec = as_vec(behaviour) if behaviour is not None else ZERO
    publish(ctx, out)
    if waiting:
        return
    for trigger, to in state.get("rules", ()):
        if as_bool(_value(ctx, trigger)):
            act["cur"] = int(to)
            _report(ctx, cfg, int(to))
            new_mode = states[int(to)].get("mode")
            if drives and new_mode is not None:
                ctx.request_mode(new_mode)
            break
