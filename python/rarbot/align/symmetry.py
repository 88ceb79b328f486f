"""Bottlenecks of rotationally symmetric objects.

A can looks the same, and is grasped as well, from b^W turned by any angle about its axis; a
box from b^W turned by a half turn. The catalog declares each object's order n of symmetry
about its vertical axis (ObjectSpec::rotational_symmetry: 1 none, n >= 2 n-fold, 0
continuous), collection records it in the demonstration's attributes, and:

- training labels each observation with the nearest equivalent bottleneck (nearest in yaw),
  not with b^W itself: otherwise identical images carry labels that differ by the turn, MSE
  learns their mean, and the servo loop never satisfies its 2 degree stop rule;
- the alignment error of a trial is measured to the nearest equivalent bottleneck.

Poses here are 4-DoF (x, y, z, theta) rows in one frame (world, or the frame of b), with the
object's axis at `axis` (x, y) in that frame.
"""

from __future__ import annotations

import numpy as np

from rarbot import constants as C
from rarbot.align.errors import AlignDataError
from rarbot.align.frames import poses_from_labels, relative_labels, wrap_angle

NONE = 1  # no symmetry: only b^W itself
CONTINUOUS = 0


def check_order(order: int, where: str = "rotational_symmetry") -> int:
    """The order as an int >= 0, or an AlignDataError naming `where`."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise AlignDataError(
            f"{where}: expected an integer >= 0 (0 continuous, 1 none, n n-fold), got {order!r}"
        )
    return int(order)


def symmetry_turn(live_theta: np.ndarray, goal_theta: np.ndarray, order: int) -> np.ndarray:
    """The turn phi of the goal about the object's axis (a multiple of 2 pi / order; any angle
    when continuous; 0 without symmetry) that brings its yaw nearest to the live yaw."""
    dth = wrap_angle(np.asarray(live_theta, float) - np.asarray(goal_theta, float))
    if order == CONTINUOUS:
        return dth
    if order == NONE:
        return np.zeros_like(dth)
    step = 2 * np.pi / order
    return step * np.round(dth / step)


def turn_about_axis(q: np.ndarray, axis: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Poses q [N,4] turned by phi [N] about the vertical line through axis ([2] or [N,2])."""
    q = np.atleast_2d(np.asarray(q, float))
    axis = np.broadcast_to(np.asarray(axis, float), (len(q), 2))
    c, s = np.cos(phi), np.sin(phi)
    rx, ry = q[:, 0] - axis[:, 0], q[:, 1] - axis[:, 1]
    return np.column_stack(
        [
            axis[:, 0] + c * rx - s * ry,
            axis[:, 1] + s * rx + c * ry,
            q[:, 2],
            wrap_angle(q[:, 3] + phi),
        ]
    )


def nearest_equivalent(p: np.ndarray, q: np.ndarray, axis: np.ndarray, order: int) -> np.ndarray:
    """For each row: the equivalent of goal pose q nearest in yaw to live pose p."""
    p, q = np.atleast_2d(np.asarray(p, float)), np.atleast_2d(np.asarray(q, float))
    q = np.broadcast_to(q, p.shape)
    return turn_about_axis(q, axis, symmetry_turn(p[:, 3], q[:, 3], order))


def symmetric_labels(labels: np.ndarray, axis_in_b: np.ndarray, order: int) -> np.ndarray:
    """Labels d^E(p_i -> b) [N,4] -> d^E(p_i -> nearest equivalent of b): with continuous
    symmetry the yaw label is 0 and the translation brings the camera over the object at the
    current yaw."""
    labels = np.asarray(labels, float)
    if order == NONE or len(labels) == 0:
        return labels.copy()
    p = poses_from_labels(labels)
    return symmetric_relative_labels(p, np.zeros_like(p), axis_in_b, order)


def symmetric_relative_labels(
    p: np.ndarray, q: np.ndarray, axis_in_b: np.ndarray, order: int
) -> np.ndarray:
    """d^E(p -> nearest equivalent of q) for live and goal poses in the frame of b."""
    if order == NONE:
        return relative_labels(p, q)
    return relative_labels(p, nearest_equivalent(p, q, axis_in_b, order))


def demo_symmetry(demo, where: str) -> tuple[int, np.ndarray | None]:
    """(order, object axis in the frame of b) of a rarbot.buffer.Demonstration. Demonstrations
    without the attribute (real robots, older buffers) have no symmetry; a symmetric one needs
    the object's placement to know where its axis is."""
    attrs = getattr(demo, "attributes", None) or {}
    order = check_order(
        attrs.get(C.ATTRS_ROTATIONAL_SYMMETRY, NONE),
        f"{where}: attribute '{C.ATTRS_ROTATIONAL_SYMMETRY}'",
    )
    if order == NONE:
        return order, None
    placement = attrs.get(C.ATTRS_PLACEMENT)
    if placement is None or len(placement) != 3 or not np.all(np.isfinite(placement)):
        raise AlignDataError(
            f"{where}: attribute '{C.ATTRS_PLACEMENT}': expected [x, y, yaw] of the object "
            f"(where its symmetry axis is, as rotational_symmetry is {order}), got {placement!r}"
        )
    b = np.asarray(demo.bottleneck_pose, float)[None]
    origin = np.array([[float(placement[0]), float(placement[1]), 0.0, 0.0]])
    return order, relative_labels(b, origin)[0, :2]


def symmetric_error(
    final: np.ndarray, bottleneck: np.ndarray, axis_world: np.ndarray | None, order: int
) -> np.ndarray:
    """d^E(final -> the equivalent of b^W nearest to it), world poses [4] -> [4]."""
    p = np.atleast_2d(np.asarray(final, float))
    q = np.atleast_2d(np.asarray(bottleneck, float))
    return symmetric_relative_labels(p, q, axis_world, NONE if axis_world is None else order)[0]
