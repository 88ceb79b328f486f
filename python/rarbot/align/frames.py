"""4-DoF pose algebra of the alignment data, vectorised over rows (numpy twins of
cpp/include/rarbot/geometry.h; no torch, no _core, so datasets load without either).

A label d^E_i = d^E(p_i -> b) is b in the yaw frame of p_i; poses "in the frame of b" put b at 0.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wraps angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def poses_from_labels(labels: np.ndarray) -> np.ndarray:
    """d^E_i [N,4] -> p_i [N,4] in the frame of b (b = 0): theta = -d_theta, xyz = -R(theta) d_xyz."""
    th = -labels[:, 3]
    c, s = np.cos(th), np.sin(th)
    x = -(c * labels[:, 0] - s * labels[:, 1])
    y = -(s * labels[:, 0] + c * labels[:, 1])
    return np.column_stack([x, y, -labels[:, 2], th])


def relative_labels(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """d^E(p -> q) row-wise (d^E of geometry.h; evaluate.displacement_in_ee is its one-pose form)."""
    c, s = np.cos(p[:, 3]), np.sin(p[:, 3])
    dx, dy = q[:, 0] - p[:, 0], q[:, 1] - p[:, 1]
    return np.column_stack(
        [c * dx + s * dy, -s * dx + c * dy, q[:, 2] - p[:, 2], wrap_angle(q[:, 3] - p[:, 3])]
    )


def turn_about_camera(p: np.ndarray, alpha: np.ndarray, camera_xy: np.ndarray) -> np.ndarray:
    """Poses p [N,4] turned by alpha [N] about the optical axis of a downward-looking camera at
    camera_xy ([2] or [N,2], in the end-effector's yaw frame): the camera stays where it is,
    the end-effector swings around it."""
    p = np.asarray(p, float)
    th = p[:, 3] + alpha
    turned = np.column_stack([np.zeros((len(p), 3)), th])  # the camera's offset at the new yaw
    xy = camera_positions(p, camera_xy) - camera_positions(turned, camera_xy)
    return np.column_stack([xy, p[:, 2], wrap_angle(th)])


def camera_positions(p: np.ndarray, camera_xy: np.ndarray) -> np.ndarray:
    """(x, y) [N,2] of a camera at camera_xy (in the end-effector's yaw frame) for poses p [N,4]."""
    cam = np.broadcast_to(np.asarray(camera_xy, float), (len(p), 2))
    c, s = np.cos(p[:, 3]), np.sin(p[:, 3])
    return p[:, :2] + np.column_stack(
        [c * cam[:, 0] - s * cam[:, 1], s * cam[:, 0] + c * cam[:, 1]]
    )


def stretch_laterally(p: np.ndarray, scale: np.ndarray, camera_xy: np.ndarray) -> np.ndarray:
    """Poses p [N,4] after the world is stretched horizontally by scale [N] about the vertical
    axis through the origin, the arm moved so that a downward camera at camera_xy (yaw frame)
    sees the stretched world from the stretched camera position: heights and yaws are kept,
    the camera's (x, y) is multiplied by scale and the end-effector follows it."""
    p = np.asarray(p, float)
    k = np.broadcast_to(np.asarray(scale, float), (len(p),))[:, None]
    cam = camera_positions(p, camera_xy)
    xy = p[:, :2] + (k - 1.0) * cam
    return np.column_stack([xy, p[:, 2:]])


def end_effector_to_camera(d: np.ndarray, camera_xy: np.ndarray) -> np.ndarray:
    """d^E [N,4] -> the same move seen by a downward camera at camera_xy ([2], yaw frame): the
    camera's displacement in its own frame, d^C = C^-1 d^E C with C the camera offset. Heights
    and turns are the same; (x, y) loses the swing (I - R(theta)) c that turning the
    end-effector gives the camera."""
    d = np.array(d, dtype=float)
    turn = np.column_stack([np.zeros((len(d), 3)), d[:, 3]])  # R(theta) c, as in turn_about_camera
    d[:, :2] -= np.asarray(camera_xy, float) - camera_positions(turn, camera_xy)
    return d
