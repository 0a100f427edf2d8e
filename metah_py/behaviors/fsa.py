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

Product modes (``docs/mlab2mh.md``, Modes): every top-level FSA of the robot has
``holds`` (mode -> its state index in that mode) and ``switch`` (mode -> target state
index -> mode). When it moves, it asks the runtime (``ctx.request_mode``) for the mode
its move leads to from the current mode: only that combination's nodes run in it. Until
the runtime is in a mode that holds its new state, the FSA outputs the new behaviour if it
is already available and the zero vector otherwise, and does not evaluate the new state's
rules (their triggers may not run yet). If the runtime switched to a mode that does not
hold its state (another FSA's change, requested in the same interval, was taken instead),
it asks again from that mode, once per mode. When the runtime switched by itself (it
fires a declared transition when the trigger publishes ``True``, ``docs/runtime.md``
"Modes") to a mode that holds the target of one of the current state's rules while this
FSA had not moved, the FSA follows: that state becomes current. Sub-FSAs run in every
mode of their parent and never request modes.

Per-FSA modes (no ``switch``: the product exceeded its limit): the FSA that
``drives_modes`` requests its new state's ``mode``, the others never request modes.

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
    switch, holds = cfg.get("switch"), cfg.get("holds")
    here = ctx.mode
    if isinstance(switch, Mapping) and isinstance(holds, Mapping):
        # product modes: the mode must hold this FSA's state (module doc)
        waiting = here is not None and here in holds and int(holds[here]) != cur
        if waiting and here is not None and not act.get("moved"):
            # the runtime took one of this state's moves on its trigger by itself
            # (``mode a -> b when P.PORT;``, docs/runtime.md "Modes"): follow it
            took = _taken(state, int(holds[here]))
            if took is not None:
                cur = act["cur"] = took
                state = states[cur]
                _report(ctx, cfg, cur)
                waiting = False
        if waiting and here is not None and act.get("asked") != here:
            _ask(ctx, act, switch, here, cur)  # another FSA's change replaced ours
        if not waiting:
            act["moved"] = False
    else:
        mode = state.get("mode")
        waiting = drives and mode is not None and here is not None and here != mode
        if waiting and not act.get("moved"):
            took = next((int(to) for _, to in state.get("rules", ())
                         if states[int(to)].get("mode") == here), None)
            if took is not None:
                cur = act["cur"] = took
                state = states[cur]
                _report(ctx, cfg, cur)
                waiting = False
        if not waiting:
            act["moved"] = False
    behaviour = _value(ctx, state["behaviour"])
    out: Vec = as_vec(behaviour) if behaviour is not None else ZERO
    publish(ctx, out)
    if waiting:
        return
    for trigger, to in state.get("rules", ()):
        if as_bool(_value(ctx, trigger)):
            act["cur"] = int(to)
            act["moved"] = True
            _report(ctx, cfg, int(to))
            if isinstance(switch, Mapping):
                if here is not None:
                    _ask(ctx, act, switch, here, int(to))
                break
            new_mode = states[int(to)].get("mode")
            if drives and new_mode is not None:
                ctx.request_mode(new_mode)
            break


def _taken(state: Mapping[str, Any], held: int) -> int | None:
    """``held`` if one of ``state``'s rules leads there (the move the runtime took)."""
    return held if any(int(to) == held for _, to in state.get("rules", ())) else None


def _ask(ctx: Ctx, act: dict[str, Any], switch: Mapping[str, Any], here: str,
         to: int) -> None:
    """Request the mode this FSA's move to state ``to`` leads to from mode ``here``."""
    table = switch.get(here)
    target = table.get(str(to)) if isinstance(table, Mapping) else None
    act["asked"] = here
    if isinstance(target, str):
        ctx.request_mode(target)
