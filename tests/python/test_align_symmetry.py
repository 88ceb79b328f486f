"""Symmetric objects: observations that look the same get the same training target, and the
alignment error is measured to the nearest equivalent bottleneck."""

import numpy as np
import pytest

from rarbot import constants as C
from rarbot.align.dataset import AlignDataError, AlignDemo
from rarbot.align.evaluate import apply_displacement
from rarbot.align.frames import poses_from_labels, relative_labels
from rarbot.align.goal_swap import GoalSwapSampler
from rarbot.align.symmetry import (
    demo_symmetry,
    nearest_equivalent,
    symmetric_error,
    symmetric_labels,
    turn_about_axis,
)

AXIS = np.array([0.07, -0.01])  # the object's axis in the frame of b (camera offset aside)


def random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(0.0, 0.4, n), rng.uniform(-3, 3, n)]
    )


def labels_of(p):
    return relative_labels(p, np.zeros((len(p), 4)))


@pytest.mark.parametrize("order, angle", [(0, 1.234), (0, -2.9), (2, np.pi), (4, np.pi / 2)])
def test_poses_that_see_the_same_get_the_same_target(order, angle):
    # p and p turned about the object's axis by a symmetry angle see the same image
    p = random_poses(50)
    q = turn_about_axis(p, AXIS, np.full(len(p), angle))
    a = symmetric_labels(labels_of(p), AXIS, order)
    b = symmetric_labels(labels_of(q), AXIS, order)
    assert np.allclose(a, b, atol=1e-9)
    assert not np.allclose(labels_of(p), labels_of(q))  # the raw labels differ


def test_without_symmetry_the_targets_are_the_labels():
    p = random_poses(20)
    assert np.array_equal(symmetric_labels(labels_of(p), AXIS, 1), labels_of(p))
    q = turn_about_axis(p, AXIS, np.full(len(p), np.pi))
    assert not np.allclose(symmetric_labels(labels_of(q), AXIS, 1), labels_of(p))


def test_targets_lead_to_an_equivalent_bottleneck():
    p = random_poses(40, seed=3)
    for order in (0, 2, 3):
        t = symmetric_labels(labels_of(p), AXIS, order)
        reached = np.stack([apply_displacement(pi, ti) for pi, ti in zip(p, t, strict=True)])
        # the same distance from the axis and height as b, and a yaw that is a symmetry angle
        r = np.linalg.norm(reached[:, :2] - AXIS, axis=1)
        assert np.allclose(r, np.linalg.norm(AXIS), atol=1e-9)
        assert np.allclose(reached[:, 2], 0.0, atol=1e-12)
        if order == 0:
            assert np.allclose(t[:, 3], 0.0, atol=1e-12)  # no turn needed
        else:
            k = reached[:, 3] / (2 * np.pi / order)
            assert np.allclose(k, np.round(k), atol=1e-9)
            assert np.all(np.abs(t[:, 3]) <= np.pi / order + 1e-9)  # the nearest one


def test_nearest_equivalent_picks_the_closer_half_turn():
    b = np.array([0.3, 0.1, 0.2, 0.0])
    axis = np.array([0.3, 0.03])
    near = nearest_equivalent(np.array([0.0, 0.0, 0.2, 3.0]), b, axis, 2)[0]
    assert near[3] == pytest.approx(-np.pi)
    assert near[:2] == pytest.approx([0.3, -0.04])
    assert np.allclose(nearest_equivalent(np.array([0, 0, 0.2, 1.0]), b, axis, 2)[0], b)


def test_error_to_the_nearest_equivalent():
    b = np.array([0.3, 0.1, 0.25, 0.4])
    axis = np.array([0.33, 0.08])
    turned = turn_about_axis(b[None], axis, np.array([np.pi]))[0]
    assert np.allclose(symmetric_error(turned, b, axis, 2), 0.0, atol=1e-12)
    assert np.allclose(symmetric_error(turned, b, axis, 0), 0.0, atol=1e-12)
    raw = symmetric_error(turned, b, axis, 1)
    assert np.linalg.norm(raw[:3]) > 0.05 and abs(raw[3]) == pytest.approx(np.pi)
    # 2-fold symmetry does not excuse a quarter turn
    quarter = turn_about_axis(b[None], axis, np.array([np.pi / 2]))[0]
    assert abs(symmetric_error(quarter, b, axis, 2)[3]) == pytest.approx(np.pi / 2)


class _Demo:
    def __init__(self, attributes, bottleneck_pose=(0.1, 0.0, 0.3, 0.5)):
        self.attributes = attributes
        self.bottleneck_pose = np.asarray(bottleneck_pose)


def test_demo_symmetry_reads_the_attributes_and_names_bad_ones():
    order, axis = demo_symmetry(
        _Demo({C.ATTRS_ROTATIONAL_SYMMETRY: 0, C.ATTRS_PLACEMENT: [0.1, 0.07, 0]}), "d"
    )
    assert order == 0
    # the object at (0.1, 0.07) seen from b at (0.1, 0) with yaw 0.5: 7 cm along b's rotated y
    assert axis == pytest.approx([0.07 * np.sin(0.5), 0.07 * np.cos(0.5)])
    assert demo_symmetry(_Demo({}), "d") == (1, None)  # real-robot demos: no symmetry assumed
    with pytest.raises(AlignDataError, match="demo_7.h5.*'placement'"):
        demo_symmetry(_Demo({C.ATTRS_ROTATIONAL_SYMMETRY: 2}), "demo_7.h5")
    for bad in (-1, "round", 1.5, True):
        with pytest.raises(AlignDataError, match="rotational_symmetry"):
            demo_symmetry(_Demo({C.ATTRS_ROTATIONAL_SYMMETRY: bad}), "d")


def _align_demo(labels, order, axis):
    n = len(labels)
    img = np.zeros((n, 8, 8, 3), np.uint8)
    depth = np.zeros((n, 8, 8), np.float32)
    return AlignDemo(
        "d", "o", "c", "train", img[0], depth[0], img, depth, labels, symmetry=order, axis_in_b=axis
    )


def test_align_demo_trains_on_symmetric_targets():
    p = random_poses(30, seed=5)
    d = _align_demo(labels_of(p), 0, AXIS)
    assert np.allclose(d.targets[:, 3], 0.0)
    assert np.array_equal(d.labels, labels_of(p))  # the raw labels stay (poses, depths)
    with pytest.raises(AlignDataError, match="axis_in_b"):
        _align_demo(labels_of(p), 2, None)


def test_goal_swap_pairs_of_a_symmetric_object_target_the_nearest_equivalent():
    rng = np.random.default_rng(1)
    n = 200
    labels = np.column_stack([rng.uniform(-0.1, 0.1, (n, 3)), rng.uniform(-3, 3, n)])
    demo = _align_demo(labels, 0, AXIS)
    rows = np.column_stack([np.zeros(n, int), np.arange(n)])
    s = GoalSwapSampler.build([demo], rows, radius_m=0.08, k=5)
    _, live, goal, rel = s.sample(np.zeros(40, int), np.random.default_rng(2))
    assert np.allclose(rel[:, 3], 0.0, atol=1e-12)
    p = poses_from_labels(labels)
    want = relative_labels(p[live], nearest_equivalent(p[live], p[goal], AXIS, 0))
    assert np.allclose(rel, want)
