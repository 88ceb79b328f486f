"""The scripted person's hand on the FR3 scene: the poses a person's hand would move the arm
through in teach mode, for the grasp task, as rarbot's simulator scripts its own hand
(cpp/src/sim/demonstrator.cc ``ScriptedHand`` / ``ExpertPlan``), computed here because the
driver process has no rarbot World: the object's pose comes from the scene's state, the plan's
numbers from the scene JSON (the catalog's bottleneck and grasp parameters).

Phases: ``bottleneck`` (from where the hand is to b^W = the object's pose applied to the
bottleneck in the object frame, at a person's unhurried 10 cm/s and 0.5 rad/s, at least 1 s)
and ``demonstrate`` (above the grasp, down to it, close, lift by lift_height + 4 cm, hold for
hold_time + 0.4 s: the simulator's plan, waypoint for waypoint). Between waypoints the hand
moves at a constant end-effector twist (the SE(3) log), sampled every dt."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from rarbot import geometry

HAND_PHASES = ("bottleneck", "demonstrate")
# rarbot's finger length: E (the finger base) is this far above the fingertips at a grasp
# (demonstrator.cc kFingerLength). The FR3's E is placed to match it (docs/franka.md, Frames).
FINGER_LENGTH_M = 0.05
PERSON_SPEED_M_S = 0.10
PERSON_SPIN_RAD_S = 0.5


def object_frame_to_world(
    obj: geometry.Pose4, x: float, y: float, z: float, yaw: float
) -> np.ndarray:
    """T_WE of the gripper-down pose (x, y, z, yaw) given in the object's 4-DoF frame."""
    c, s = math.cos(obj.theta), math.sin(obj.theta)
    return geometry.end_effector_to_se3(
        geometry.Pose4(
            obj.x + c * x - s * y,
            obj.y + s * x + c * y,
            obj.z + z,
            geometry.wrap_angle(obj.theta + yaw),
        )
    )


def bottleneck_in_world(obj: geometry.Pose4, bottleneck_in_object: Sequence[float]) -> np.ndarray:
    """b^W as T_WE: the catalog's bottleneck displacement applied to the object's pose."""
    b = geometry.apply_displacement(obj, geometry.Pose4(*bottleneck_in_object))
    return geometry.end_effector_to_se3(b)


def hand_plan(
    phase: str,
    start: np.ndarray,
    obj: geometry.Pose4,
    bottleneck_in_object: Sequence[float],
    grasp: Mapping[str, float],
) -> list[tuple[np.ndarray, float, float]]:
    """The phase's waypoints (T_WE, gripper command, seconds to reach it) from `start`."""
    if phase == "bottleneck":
        b = bottleneck_in_world(obj, bottleneck_in_object)
        distance = float(np.linalg.norm(b[:3, 3] - start[:3, 3]))
        cos_angle = (np.trace(start[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
        angle = math.acos(max(-1.0, min(1.0, cos_angle)))
        seconds = max(1.0, distance / PERSON_SPEED_M_S, angle / PERSON_SPIN_RAD_S)
        return [(b, 0.0, seconds)]
    if phase != "demonstrate":
        raise ValueError(f"scripted hand: phase: expected one of {HAND_PHASES}, got {phase!r}")
    missing = [
        k
        for k in ("grasp_x", "grasp_y", "grasp_z", "grasp_yaw", "lift_height", "hold_time")
        if k not in grasp
    ]
    if missing:
        raise ValueError(
            f"scripted hand: the scene's grasp parameters lack {missing} (expected the "
            "catalog's grasp_* and lift_height, hold_time: restart `rarbot robot franka-sim`)"
        )
    gx, gy, gz, yaw = (grasp[k] for k in ("grasp_x", "grasp_y", "grasp_z", "grasp_yaw"))
    z = gz + FINGER_LENGTH_M
    above = object_frame_to_world(obj, gx, gy, z + 0.04, yaw)
    at = object_frame_to_world(obj, gx, gy, z, yaw)
    lifted = object_frame_to_world(obj, gx, gy, z + grasp["lift_height"] + 0.04, yaw)
    return [
        (above, 0.0, 1.2),
        (at, 0.0, 0.8),
        (at, 1.0, 0.6),
        (lifted, 1.0, 1.5),
        (lifted, 1.0, grasp["hold_time"] + 0.4),
    ]


def sample_plan(
    start: np.ndarray, plan: Sequence[tuple[np.ndarray, float, float]], dt: float
) -> tuple[list[np.ndarray], list[float]]:
    """The hand's pose every dt along the plan: a constant body twist per waypoint (the
    simulator's PlanToTrajectory), integrated from `start`."""
    if not (dt > 0):
        raise ValueError(f"scripted hand: dt: expected > 0 s, got {dt}")
    poses: list[np.ndarray] = []
    gripper: list[float] = []
    frm = np.asarray(start, dtype=float)
    T = frm
    for target, grip, seconds in plan:
        n = max(1, int(round(seconds / dt)))
        xi = geometry.log_se3(np.linalg.inv(frm) @ target) / (n * dt)
        twist = geometry.Twist(v=tuple(xi[:3]), w=tuple(xi[3:]))
        for _ in range(n):
            T = geometry.integrate_twist(T, twist, dt)
            poses.append(T)
            gripper.append(float(grip))
        frm = target
    return poses, gripper
