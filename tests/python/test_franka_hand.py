"""The FR3 scene's scripted hand plan (rarbot.robots.franka.hand) and the driver's wrist and
reach guard on move_to, without an arm: pure geometry, checked against rarbot's own
definitions (the bottleneck is apply_displacement of the object pose; the grasp heights are
the catalog's, E 5 cm above the fingertips)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rarbot import _core, geometry
from rarbot.robots.franka import hand
from rarbot.robots.franka.driver import (
    REACH_M,
    WRIST_LIMIT_RAD,
    FrankaConfig,
    FrankaDriver,
    FrankaError,
)

GRASP = {
    "grasp_x": 0.01,
    "grasp_y": -0.02,
    "grasp_z": 0.087,
    "grasp_yaw": 0.3,
    "lift_height": 0.10,
    "hold_time": 2.0,
}
OBJ = geometry.Pose4(0.05, -0.03, 0.0, 0.7)
B_IN_OBJ = (0.0, 0.07, 0.287, 0.0)


def test_bottleneck_phase_reaches_b_world_at_a_persons_pace():
    start = geometry.end_effector_to_se3(geometry.Pose4(0.0, 0.0, 0.70, 0.0))
    plan = hand.hand_plan("bottleneck", start, OBJ, B_IN_OBJ, GRASP)
    poses, grip = hand.sample_plan(start, plan, 0.05)
    b = geometry.apply_displacement(OBJ, geometry.Pose4(*B_IN_OBJ))
    end = geometry.end_effector_from_se3(poses[-1])
    assert np.allclose(end.translation(), b.translation(), atol=1e-9)
    assert abs(geometry.wrap_angle(end.theta - b.theta)) < 1e-9
    assert set(grip) == {0.0}
    steps = np.diff(np.stack([start[:3, 3]] + [p[:3, 3] for p in poses]), axis=0)
    speed = np.linalg.norm(steps, axis=1) / 0.05
    assert speed.max() <= hand.PERSON_SPEED_M_S + 1e-9  # 10 cm/s at most
    assert len(poses) * 0.05 >= 1.0


def test_demonstrate_phase_is_the_simulators_grasp_plan():
    at_b = hand.bottleneck_in_world(OBJ, B_IN_OBJ)
    plan = hand.hand_plan("demonstrate", at_b, OBJ, B_IN_OBJ, GRASP)
    heights = [round(float(T[2, 3]), 6) for T, _, _ in plan]
    z = GRASP["grasp_z"] + hand.FINGER_LENGTH_M
    assert heights == pytest.approx([z + 0.04, z, z, z + 0.14, z + 0.14])
    assert [g for _, g, _ in plan] == [0.0, 0.0, 1.0, 1.0, 1.0]
    assert [s for _, _, s in plan] == pytest.approx([1.2, 0.8, 0.6, 1.5, 2.4])
    grasp = geometry.end_effector_from_se3(plan[1][0])
    c, s = math.cos(OBJ.theta), math.sin(OBJ.theta)
    expected = (OBJ.x + c * 0.01 + s * 0.02, OBJ.y + s * 0.01 - c * 0.02)
    assert (grasp.x, grasp.y) == pytest.approx(expected)
    assert geometry.wrap_angle(grasp.theta - (OBJ.theta + 0.3)) == pytest.approx(0.0)
    poses, grip = hand.sample_plan(at_b, plan, 0.05)
    assert len(poses) == round(6.5 / 0.05)
    assert np.allclose(poses[-1], plan[-1][0], atol=1e-9)
    # Every pose points down: the plan is 4-DoF.
    assert all(abs(p[2, 2] + 1.0) < 1e-9 for p in poses)


def test_plan_refuses_unknown_phase_and_missing_parameters():
    start = np.eye(4)
    with pytest.raises(ValueError, match="expected one of"):
        hand.hand_plan("wave", start, OBJ, B_IN_OBJ, GRASP)
    with pytest.raises(ValueError, match="lift_height"):
        hand.hand_plan("demonstrate", start, OBJ, B_IN_OBJ, {"grasp_x": 0.0})


class _State:
    def __init__(self, q7: float) -> None:
        self.q = [0.0] * 6 + [q7]


class _Robot:
    def __init__(self, q7: float) -> None:
        self.state = _State(q7)


def _driver(q7: float, here: geometry.Pose4) -> FrankaDriver:
    d = FrankaDriver(FrankaConfig(base_in_world=(-0.55, 0.0, 0.13, 0.0)))
    d._robot = _Robot(q7)
    d._franky = type("franky", (), {"NetworkException": OSError})
    d.ee_pose = lambda: here  # type: ignore[method-assign]
    return d


def test_wrist_takes_the_turn_that_keeps_the_last_joint_in_range():
    here = geometry.Pose4(0.0, 0.0, 0.4, -1.5)
    d = _driver(0.7, here)  # q7 ~ -0.79 - theta at the start pose's azimuth
    near = d._wrist_waypoints(geometry.Pose4(0.0, 0.0, 0.4, -1.0))
    assert len(near) == 1 and near[0].theta == pytest.approx(-1.0)
    # 2.0 rad: the short turn (-2.78, through -pi) would put q7 at 3.48 rad, the long one
    # (+3.5) at -2.8: both past the limit less its margin, so unreachable, named.
    with pytest.raises(FrankaError, match="last joint"):
        d._wrist_waypoints(geometry.Pose4(0.0, 0.0, 0.4, 2.0))
    # From q7 = 2.0 a turn to +2.5 rad: the short way (-2.28 via pi) needs q7 = 4.3; the long
    # way (+4.0 rad) q7 = -2.0: taken, in parts a Cartesian motion turns unambiguously.
    d = _driver(2.0, geometry.Pose4(0.0, 0.0, 0.4, -1.5))
    parts = d._wrist_waypoints(geometry.Pose4(0.0, 0.0, 0.4, 2.5))
    assert len(parts) == 3
    turns = np.diff([-1.5] + [p.theta for p in parts])
    assert all(0 < geometry.wrap_angle(t) <= 1.5 for t in turns)
    q7_end = 2.0 - sum(geometry.wrap_angle(t) for t in turns)
    assert abs(q7_end) <= WRIST_LIMIT_RAD


def test_reach_refuses_a_wrist_beyond_the_arm():
    d = _driver(-0.79, geometry.Pose4(0.0, 0.0, 0.4, 0.0))
    with pytest.raises(FrankaError, match=f"beyond the arm's {REACH_M}"):
        d._wrist_waypoints(geometry.Pose4(0.14, 0.13, 0.795, 0.0))  # 0.86 m: failed on franky-sim
    assert len(d._wrist_waypoints(geometry.Pose4(0.14, 0.18, 0.54, 0.0))) == 1  # 0.75 m: reached


def test_move_to_names_the_unreachable_yaw():
    d = _driver(2.6, geometry.Pose4(0.0, 0.0, 0.4, -1.5))
    d._teach = False
    d.config.workspace_min, d.config.workspace_max = (-1, -1, 0), (1, 1, 1)
    result = d.move_to(_core.Pose4(0.0, 0.0, 0.4, -2.5))
    assert not result.ok and result.reason.startswith("unreachable: yaw"), result.reason
