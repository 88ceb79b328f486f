"""rarbot._core geometry bindings against a pure-numpy reference on random inputs."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rarbot import geometry as g

PI = np.pi
coord = st.floats(-2.0, 2.0, allow_nan=False)
angle = st.floats(-10.0, 10.0, allow_nan=False)
pose_arrays = st.tuples(coord, coord, coord, angle).map(np.array)
vec3 = arrays(np.float64, 3, elements=st.floats(-2.0, 2.0, allow_nan=False))
SETTINGS = settings(max_examples=200, deadline=None)


# ---- the reference: straight numpy from the definitions in cpp/include/rarbot/geometry.h ----


def ref_wrap(a):
    return (np.asarray(a) + PI) % (2 * PI) - PI


def ref_rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def ref_displacement(p, b):
    p, b = np.asarray(p, float), np.asarray(b, float)
    xyz = ref_rz(p[3]).T @ (b[:3] - p[:3])
    return np.array([*xyz, ref_wrap(b[3] - p[3])])


def ref_apply(p, d):
    p, d = np.asarray(p, float), np.asarray(d, float)
    return np.array([*(p[:3] + ref_rz(p[3]) @ d[:3]), ref_wrap(p[3] + d[3])])


def ref_yaw_frame(p):
    T = np.eye(4)
    T[:3, :3] = ref_rz(p[3])
    T[:3, 3] = p[:3]
    return T


def ref_end_effector(p):
    return ref_yaw_frame(p) @ np.diag([1.0, -1.0, -1.0, 1.0])


def hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def ref_expm(X):
    """Matrix exponential by scaling and squaring of a Taylor series (independent of C++)."""
    k = max(0, int(np.ceil(np.log2(max(np.abs(X).sum(axis=1).max(), 1e-300)))) + 4)
    Y = X / 2.0**k
    out, term = np.eye(4), np.eye(4)
    for n in range(1, 25):
        term = term @ Y / n
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def ref_exp_se3(xi):
    X = np.zeros((4, 4))
    X[:3, :3] = hat(xi[3:])
    X[:3, 3] = xi[:3]
    return ref_expm(X)


def angle_dist(a, b):
    return np.abs(ref_wrap(np.asarray(a) - np.asarray(b)))


# ---- tests ----


def test_wrap_angle_edges():
    assert g.wrap_angle(PI) == -PI
    assert g.wrap_angle(-PI) == -PI
    assert g.wrap_angle(0.0) == 0.0
    assert g.wrap_angle(3 * PI) == -PI
    out = g.wrap_angle(np.array([PI, -PI, 2 * PI, 7.0, -7.0]))
    assert out.shape == (5,)
    assert np.all(out >= -PI) and np.all(out < PI)
    assert np.isnan(g.wrap_angle(float("nan")))


@SETTINGS
@given(arrays(np.float64, 16, elements=st.floats(-1e4, 1e4, allow_nan=False)))
def test_wrap_angle_matches_reference(a):
    out = g.wrap_angle(a)
    assert np.all(out >= -PI) and np.all(out < PI)
    np.testing.assert_array_less(angle_dist(out, ref_wrap(a)), 1e-9)


@SETTINGS
@given(pose_arrays, pose_arrays)
def test_displacement_matches_reference_and_round_trips(p, b):
    d = g.displacement_in_end_effector(g.Pose4.from_numpy(p), g.Pose4.from_numpy(b))
    ref = ref_displacement(p, b)
    np.testing.assert_allclose(d.to_numpy()[:3], ref[:3], atol=1e-12)
    assert angle_dist(d.theta, ref[3]) < 1e-12
    back = g.apply_displacement(g.Pose4.from_numpy(p), d).to_numpy()
    np.testing.assert_allclose(back[:3], b[:3], atol=1e-12)
    assert angle_dist(back[3], b[3]) < 1e-12
    np.testing.assert_allclose(
        g.apply_displacement(g.Pose4.from_numpy(p), d).to_numpy()[:3],
        ref_apply(p, ref)[:3],
        atol=1e-12,
    )


@SETTINGS
@given(st.integers(1, 40), st.integers(0, 2**32 - 1), st.booleans())
def test_batched_forms_match_reference(n, seed, broadcast_b):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-2, 2, (n, 4))
    b = rng.uniform(-2, 2, 4) if broadcast_b else rng.uniform(-2, 2, (n, 4))
    d = g.displacements_in_end_effector(p, b)
    assert d.shape == (n, 4) and d.dtype == np.float64
    for i in range(n):
        ref = ref_displacement(p[i], b if broadcast_b else b[i])
        np.testing.assert_allclose(d[i, :3], ref[:3], atol=1e-12)
        assert angle_dist(d[i, 3], ref[3]) < 1e-12
    back = g.apply_displacements(p, d)
    target = np.broadcast_to(b, (n, 4))
    np.testing.assert_allclose(back[:, :3], target[:, :3], atol=1e-12)
    np.testing.assert_array_less(angle_dist(back[:, 3], target[:, 3]), 1e-12)
    # The displacement of a pose to itself is exactly zero.
    assert np.all(g.displacements_in_end_effector(p, p) == 0.0)


def test_batched_accepts_float32_int_and_non_contiguous():
    p = np.zeros((6, 8))[:, ::2]  # non-contiguous (6, 4)
    np.testing.assert_array_equal(
        g.displacements_in_end_effector(p, np.ones(4, np.float32))[:, :3], 1.0
    )
    assert g.apply_displacements(np.zeros(4, np.int64), np.zeros(4, np.int32)).shape == (4,)


@pytest.mark.parametrize(
    ("fn", "args", "message"),
    [
        (
            g.displacements_in_end_effector,
            (np.zeros((3, 5)), np.zeros(4)),
            r"displacements_in_end_effector: p: expected shape \(4,\) or \(N, 4\), got \(3, 5\)",
        ),
        (
            g.displacements_in_end_effector,
            (np.zeros((3, 4)), np.zeros((2, 4))),
            r"p has 3 rows but b has 2",
        ),
        (
            g.displacements_in_end_effector,
            (np.zeros((3, 4)), np.zeros(4, complex)),
            r"b: expected a real floating-point array, got dtype complex128",
        ),
        (
            g.apply_displacements,
            (np.zeros((2, 4)), np.zeros((2, 4, 1))),
            r"apply_displacements: d: expected shape \(4,\) or \(N, 4\), got \(2, 4, 1\)",
        ),
        (
            g.apply_displacements,
            (np.zeros((2, 4), bool), np.zeros(4)),
            r"p: expected a real floating-point array, got dtype bool",
        ),
        (g.exp_se3, (np.zeros(5),), r"exp_se3: xi: expected shape \(6,\)"),
        (g.log_se3, (np.eye(3),), r"log_se3: T: expected shape \(4, 4\)"),
        (g.log_se3, (2 * np.eye(4),), r"log_se3: T: expected a rigid transform"),
        (
            g.end_effector_from_se3,
            (np.diag([1.0, 1.0, -1.0, 1.0]),),
            r"end_effector_from_se3: T: expected a rigid transform",
        ),
        (g.end_effector_from_se3, (np.full((4, 4), np.nan),), r"expected finite values"),
        (g.Pose4.from_numpy, (np.zeros(3),), r"Pose4.from_numpy: a: expected shape \(4,\)"),
        (g.Twist, (np.zeros(4), None), r"Twist: v: expected shape \(3,\)"),
        (g.twist_between, (np.eye(4), np.eye(4), 0.0), r"twist_between: dt: expected > 0"),
    ],
)
def test_bad_inputs_raise_value_error_naming_argument(fn, args, message):
    with pytest.raises(ValueError, match=message):
        fn(*args)


@SETTINGS
@given(pose_arrays)
def test_se3_conversions_match_reference_and_invert(p):
    pose = g.Pose4.from_numpy(p)
    np.testing.assert_allclose(g.end_effector_to_se3(pose), ref_end_effector(p), atol=1e-15)
    np.testing.assert_allclose(g.yaw_frame_to_se3(pose), ref_yaw_frame(p), atol=1e-15)
    np.testing.assert_allclose(g.gripper_down(), np.diag([1.0, -1.0, -1.0, 1.0]))
    for back in (
        g.end_effector_from_se3(g.end_effector_to_se3(pose)),
        g.yaw_frame_from_se3(g.yaw_frame_to_se3(pose)),
    ):
        np.testing.assert_allclose(back.to_numpy()[:3], p[:3], atol=1e-12)
        assert angle_dist(back.theta, p[3]) < 1e-12
        assert -PI <= back.theta < PI


@SETTINGS
@given(vec3, vec3)
def test_exp_matches_matrix_exponential_and_log_inverts(v, w):
    xi = np.concatenate([v, w])
    T = g.exp_se3(xi)
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T, ref_exp_se3(xi), atol=1e-10)
    back = g.log_se3(T)
    assert np.linalg.norm(back[3:]) <= PI + 1e-12
    np.testing.assert_allclose(g.exp_se3(back), T, atol=1e-10)
    if np.linalg.norm(w) < PI - 1e-6:
        np.testing.assert_allclose(back, xi, atol=1e-8)


@SETTINGS
@given(vec3, vec3, pose_arrays, st.floats(0.01, 2.0))
def test_integrate_twist_steps_equal_one_exact_step(v, w, p, duration):
    twist = g.Twist(v, w)
    T0 = g.end_effector_to_se3(g.Pose4.from_numpy(p))
    T = T0
    for _ in range(50):
        T = g.integrate_twist(T, twist, duration / 50)
    one = g.integrate_twist(T0, twist, duration)
    np.testing.assert_allclose(one, T0 @ ref_exp_se3(duration * twist.to_numpy()), atol=1e-10)
    np.testing.assert_allclose(T, one, atol=1e-10)
    recovered = g.twist_between(T0, one, duration)
    np.testing.assert_allclose(g.integrate_twist(T0, recovered, duration), one, atol=1e-10)


def test_pose4_and_twist_python_surface():
    p = g.Pose4(0.1, -2.0, 0.0, theta=3.5)
    assert repr(p) == "Pose4(x=0.1, y=-2, z=0, theta=3.5)"
    assert p == g.Pose4.from_numpy([0.1, -2.0, 0.0, 3.5]) and p != g.Pose4()
    np.testing.assert_array_equal(np.asarray(p), [0.1, -2.0, 0.0, 3.5])
    assert np.asarray(p, dtype=np.float32).dtype == np.float32
    np.testing.assert_array_equal(p.translation(), [0.1, -2.0, 0.0])
    p.x = 5.0
    assert p.to_numpy()[0] == 5.0
    assert pickle.loads(pickle.dumps(p)) == p
    assert not g.Pose4(float("nan")).is_finite()
    t = g.Twist([1, 2, 3], [4, 5, 6])
    np.testing.assert_array_equal(t.to_numpy(), [1, 2, 3, 4, 5, 6])
    assert g.Twist.from_numpy(np.arange(6.0)) == g.Twist([0, 1, 2], [3, 4, 5])
    assert repr(g.Twist()) == "Twist(v=[0.0, 0.0, 0.0], w=[0.0, 0.0, 0.0])"
    assert pickle.loads(pickle.dumps(t)) == t
    t.w = np.array([0.0, 0.0, 1.0])
    np.testing.assert_array_equal(t.w, [0.0, 0.0, 1.0])
