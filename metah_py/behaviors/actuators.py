"""Actuators and acting agents: drive, camera turret, gripper, and the mission's effects
on the world and the operator (messages, alerts, termination).

DRIVE and DRIVE_W_SPIN turn the coordinated vector ``v`` into a velocity command:
speed ``min(|v| * base_vel, max_vel)`` (``cautious_vel`` instead of ``max_vel`` in
cautious mode) in the direction of ``v``, sent to the robot at the job's time with the
stamp of the newest sensor reading behind it. The base (robot TOML) decides how it
turns: a differential base turns in place when the direction is more than 90° off.

Agents with a ``Vector`` output that only act (NOTIFY, ALERT, ...) output the zero
vector, so the state that runs them holds the robot still, as in MissionLab.
"""

from __future__ import annotations

import math

from metah_py.behaviors.node import Args, Run, primitive
from metah_py.behaviors.values import (
    ZERO,
    as_bool,
    as_float,
    as_reading,
    as_str,
    as_vec,
)
from metah_py.sim.config import DEFAULT_CLASSES


def _drive(a: Args, run: Run) -> object:
    v = as_vec(a["v"])
    base = as_float(a["base_vel"], 0.1)
    limit = as_float(a["cautious_vel"], 0.05) if as_bool(a["cautious_mode"]) else as_float(
        a["max_vel"], 0.2)
    n = v.norm()
    speed = min(n * base, limit)
    if n < 1e-12 or speed <= 0.0:
        vx = vy = 0.0
    else:
        vx, vy = v.x / n * speed, v.y / n * speed
    run.robot().drive(vx, vy, v.stamp, v.sonar)
    return None


_DRIVE_INPUTS = ("v", "max_vel", "base_vel", "cautious_vel", "cautious_mode")
_DRIVE_DOC = ("Drive the base with velocity min(|v| base_vel, max_vel) (cautious_vel in "
              "cautious mode) in the direction of v (robot frame).")


@primitive("DRIVE", _DRIVE_INPUTS, "void", device=True, doc=_DRIVE_DOC)
def drive(a: Args, run: Run) -> object:
    return _drive(a, run)


@primitive("DRIVE_W_SPIN", _DRIVE_INPUTS, "void", device=True,
           doc=_DRIVE_DOC + " (The wheels binding point of the cfgedit missions.)")
def drive_w_spin(a: Args, run: Run) -> object:
    return _drive(a, run)


@primitive("PANTILT", ("look_loc",), "void", device=True,
           doc="Point the camera turret at look_loc (robot frame); the vision system's "
               "field of view follows it when [vision] fov < 360.")
def pantilt(a: Args, run: Run) -> object:
    v = as_vec(a["look_loc"])
    if v.norm() > 1e-12:
        run.robot().turret(math.degrees(math.atan2(v.y, v.x)))
    return None


@primitive("PICKUP_OBJECT", ("object",), "void", device=True,
           doc="Pick up the object of the reading if the robot touches it (movable objects "
               "only; one at a time).")
def pickup_object(a: Args, run: Run) -> object:
    r = as_reading(a["object"])
    if r.obj is not None and not r.obj.carried:
        run.robot().pickup(r.obj.ident)
    return None


@primitive("DROP_IN_BASKET", ("basket",), "Vector", device=True,
           doc="Drop the carried object into the basket of the reading (a container) when "
               "the robot is next to it; outputs the zero vector.")
def drop_in_basket(a: Args, run: Run) -> object:
    r = as_reading(a["basket"])
    if r.obj is not None:
        run.robot().drop(r.obj.ident)
    return ZERO


@primitive("MARK_OBJECT", ("object", "new_class"), "void", device=True,
           doc="Change the class (colour) of the object of the reading when the robot is "
               "next to it.")
def mark_object(a: Args, run: Run) -> object:
    r = as_reading(a["object"])
    if r.obj is not None:
        dev = run.robot()
        cls = as_str(a["new_class"])
        colours = dev.object_classes().get(cls) or DEFAULT_CLASSES.get(cls) or (cls.lower(),)
        dev.mark(r.obj.ident, colours[0])
    return None


@primitive("PROBE_OBJECT", ("object",), "Vector", device=True,
           doc="Probe the object of the reading: its colour and kind are reported as an "
               "event; outputs the zero vector.")
def probe_object(a: Args, run: Run) -> object:
    r = as_reading(a["object"])
    if r.obj is not None and not run.state.get("done"):
        run.state["done"] = True
        run.robot().note("probe", ident=r.obj.ident, colour=r.obj.colour, object_kind=r.obj.kind)
    return ZERO


@primitive("HALT", (), "Vector", device=True,
           doc="Halt the robot executable: the run ends (mission complete).")
def halt(a: Args, run: Run) -> object:
    run.robot().halt("HALT")
    return ZERO


@primitive("TERMINATE_MISSION", (), "Vector", device=True,
           doc="Terminate the mission: the run ends.")
def terminate_mission(a: Args, run: Run) -> object:
    run.robot().halt("TERMINATE_MISSION")
    return ZERO


def _once(run: Run, kind: str, **data: object) -> None:
    """Record an effect once per activation of the node."""
    if not run.state.get("done"):
        run.state["done"] = True
        run.robot().note(kind, **data)


@primitive("NOTIFY", ("notifymessage",), "Vector", device=True,
           doc="Send a message to the operator and the other robots (once per activation); "
               "outputs the zero vector.")
def notify(a: Args, run: Run) -> object:
    if not run.state.get("done"):
        run.state["done"] = True
        run.robot().send(as_str(a["notifymessage"]))
    return ZERO


@primitive("NOTIFY_ROBOTS", ("notifymessage",), "Vector", device=True,
           doc="Send a message to the other robots (once per activation).")
def notify_robots(a: Args, run: Run) -> object:
    if not run.state.get("done"):
        run.state["done"] = True
        run.robot().send(as_str(a["notifymessage"]))
    return ZERO


@primitive("ALERT", ("alertsubject", "alertmessage", "use_email", "mail_recipient",
                     "attach_image"), "Vector", device=True,
           doc="Alert the operator (an event; e-mail is not sent) and set the 'alerted' "
               "database key, once per activation.")
def alert(a: Args, run: Run) -> object:
    if not run.state.get("done"):
        run.state["done"] = True
        dev = run.robot()
        dev.note("alert", subject=as_str(a["alertsubject"]), message=as_str(a["alertmessage"]))
        dev.db_set("alerted", True)
    return ZERO


@primitive("CHANGE_ROBOT_COLOR", ("color",), "Vector", device=True,
           doc="Change the robot's display colour (an event; the plot uses it).")
def change_robot_color(a: Args, run: Run) -> object:
    _once(run, "colour", colour=as_str(a["color"]))
    return ZERO


@primitive("SET_MOBILITY_TYPE", ("mobilityType",), "Vector", device=True,
           doc="Select the vehicle's mobility type (an event in the 2-D simulator).")
def set_mobility_type(a: Args, run: Run) -> object:
    _once(run, "mobility", type=as_str(a["mobilityType"]))
    return ZERO


@primitive("WAIT_FOR_PROCEED", (), "Vector", device=True,
           doc="Hold still until the operator says proceed (database key 'proceed'); "
               "outputs the zero vector (the FSA's trigger decides when to move on).")
def wait_for_proceed(a: Args, run: Run) -> object:
    _once(run, "waiting", key="proceed")
    return ZERO


@primitive("SETXYTHETA", ("new_robot_location", "new_theta"), "Vector", device=True,
           doc="Reset the position sensor's estimate to new_robot_location and new_theta "
               "(degrees), once per activation (dead-reckoning reset).")
def setxytheta(a: Args, run: Run) -> object:
    if not run.state.get("done"):
        run.state["done"] = True
        loc = as_vec(a["new_robot_location"])
        run.robot().set_estimate(loc.x, loc.y, as_float(a["new_theta"]))
    return ZERO
