"""The position sensor's estimate after a dead-reckoning reset (SETXYTHETA, the
``Localize`` agent): the robot is told "you are at (x, y) facing h" and from then on
dead-reckons in that frame, so the motion it measures agrees with the heading it was
given (sound_demo_motivated localises to (15, 12) facing 180 deg and then drives to
goals in that frame)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.sim import build_simulator
from metah_py.sim.config import BaseSpec, RobotConfig
from metah_py.sim.device import RobotDevice
from metah_py.sim.overlay import parse_overlay

S = 1_000_000_000
HOLO = BaseSpec(kind="holonomic", radius=0.25, max_speed=0.5, max_accel=5.0)


def device(start: str = "PP StartPlace 0 0 0.1\n") -> tuple[RobotDevice, list[int]]:
    d = Diagnostics()
    ov = parse_overlay("CONTROL MEASURES:\n" + start, "w.ovl", d)
    sim = build_simulator(ov, replace(RobotConfig(), base=HOLO), d)
    assert sim is not None and not d.has_errors
    clock = [0]
    return RobotDevice(sim, lambda: clock[0]), clock


def test_motion_after_a_reset_follows_the_heading_given() -> None:
    dev, clock = device()
    dev.set_estimate(15.0, 12.0, 180.0)  # true pose (0, 0, 0)
    dev.drive(0.5, 0.0)  # straight ahead: east in the world, west in the estimate
    clock[0] = 4 * S
    x, y, h = dev.position()
    tx, ty, _ = dev.sim.position(clock[0])
    assert tx > 1.5 and ty == pytest.approx(0.0, abs=1e-9)
    assert (x, y) == pytest.approx((15.0 - tx, 12.0), abs=1e-9)
    assert abs(h) == pytest.approx(180.0)


ANGLE = st.floats(-180.0, 180.0)
COORD = st.floats(-100.0, 100.0)


@settings(max_examples=200, deadline=None)
@given(true_at_reset=st.tuples(COORD, COORD, ANGLE), told=st.tuples(COORD, COORD, ANGLE),
       now=st.tuples(COORD, COORD, ANGLE))
def test_estimate_is_the_true_motion_seen_from_the_pose_given(
        true_at_reset: tuple[float, float, float], told: tuple[float, float, float],
        now: tuple[float, float, float]) -> None:
    """Independent check: the current pose expressed in the body frame of the pose at the
    reset is the same, true or estimated (a rigid change of frame)."""
    dev, _ = device()
    dev.estimate = (true_at_reset, told)
    ex, ey, eh = dev._estimated(*now)

    def body(p: tuple[float, float, float], ref: tuple[float, float, float]
             ) -> tuple[float, float, float]:
        a = math.radians(ref[2])
        dx, dy = p[0] - ref[0], p[1] - ref[1]
        dh = (p[2] - ref[2] + 180.0) % 360.0 - 180.0
        return (math.cos(a) * dx + math.sin(a) * dy, -math.sin(a) * dx + math.cos(a) * dy,
                dh)

    bt, be = body(now, true_at_reset), body((ex, ey, eh), told)
    assert be[0] == pytest.approx(bt[0], abs=1e-6)
    assert be[1] == pytest.approx(bt[1], abs=1e-6)
    turn = (be[2] - bt[2] + 180.0) % 360.0 - 180.0
    assert abs(turn) < 1e-6 or abs(abs(turn) - 360.0) < 1e-6
    assert -180.0 <= eh <= 180.0
