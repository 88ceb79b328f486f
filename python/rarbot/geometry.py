"""Geometry of retrieval, alignment and replay (re-exported from the C++ core).

Conventions (see cpp/include/rarbot/geometry.h): world z up; a 4-DoF pose is
``(x, y, z, theta)`` of the end-effector yaw frame; the physical gripper points down,
``T_WE = yaw_frame_to_se3(p) @ gripper_down()``; a displacement ``d^E`` (alignment labels and
network outputs) is expressed in the yaw frame of the current pose,
``d^E = (R_z(theta_p)^T (b_xyz - p_xyz), wrap(theta_b - theta_p))``; twists ``(v, w)`` are in
the end-effector frame and integrate exactly, ``T(t + dt) = T(t) @ exp_se3(dt * xi)``.

Batched forms take ``(N, 4)`` arrays (or ``(4,)``, broadcast against the other argument):

>>> import numpy as np
>>> from rarbot.geometry import apply_displacements, displacements_in_end_effector
>>> p = np.array([[0.0, 0.0, 0.5, np.pi / 2]])
>>> d = displacements_in_end_effector(p, np.array([0.0, 1.0, 0.4, 0.0]))
>>> np.round(d, 6).tolist()
[[1.0, 0.0, -0.1, -1.570796]]
>>> np.allclose(apply_displacements(p, d), [[0.0, 1.0, 0.4, 0.0]])
True
"""

from __future__ import annotations

from rarbot._core import (
    Pose4,
    Twist,
    apply_displacement,
    apply_displacements,
    displacement_in_end_effector,
    displacements_in_end_effector,
    end_effector_from_se3,
    end_effector_to_se3,
    exp_se3,
    gripper_down,
    integrate_twist,
    log_se3,
    twist_between,
    wrap_angle,
    yaw_frame_from_se3,
    yaw_frame_to_se3,
)

__all__ = [
    "Pose4",
    "Twist",
    "apply_displacement",
    "apply_displacements",
    "displacement_in_end_effector",
    "displacements_in_end_effector",
    "end_effector_from_se3",
    "end_effector_to_se3",
    "exp_se3",
    "gripper_down",
    "integrate_twist",
    "log_se3",
    "twist_between",
    "wrap_angle",
    "yaw_frame_from_se3",
    "yaw_frame_to_se3",
]
