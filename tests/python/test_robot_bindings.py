"""rarbot._core robot bindings: RgbdImage / MoveResult / CameraIntrinsics, and a Python robot
driver (subclass of rarbot._core.Robot) driven by C++ code with the GIL released."""

from __future__ import annotations

import gc
import pickle
import threading

import numpy as np
import pytest

from rarbot import _core
from rarbot import geometry as g


class KinematicRobot(_core.Robot):
    """A Python driver: poses jump to their targets, twists integrate exactly."""

    def __init__(self, height=4, width=5):
        super().__init__()
        self.pose = g.Pose4(0.4, -0.1, 0.3, 0.5)
        self.height, self.width = height, width
        self.calls: list[str] = []
        self.threads: set[int] = set()
        self.gripper = None

    def _log(self, name):
        self.calls.append(name)
        self.threads.add(threading.get_ident())

    def observe(self):
        self._log("observe")
        rgb = np.full((self.height, self.width, 3), 7, np.uint8)
        depth = np.full((self.height, self.width), 0.25, np.float32)
        return _core.RgbdImage(rgb, depth)

    def ee_pose(self):
        self._log("ee_pose")
        return self.pose

    def move_to(self, target_world):
        self._log("move_to")
        self.pose = target_world
        return _core.MoveResult.success()

    def apply_twist(self, twist_ee, dt):
        self._log("apply_twist")
        T = g.integrate_twist(g.end_effector_to_se3(self.pose), twist_ee, dt)
        self.pose = g.end_effector_from_se3(T)
        return _core.MoveResult.success()

    def set_gripper(self, command):
        self._log("set_gripper")
        self.gripper = command

    def stop(self):
        self._log("stop")


def expected_final_pose(n):
    pose = g.Pose4(0.4, -0.1, 0.3, 0.5)
    for _ in range(n):
        pose = g.apply_displacement(pose, g.Pose4(0.01, 0.0, 0.0, 0.1))
    return pose


@pytest.mark.parametrize("in_thread", [True, False])
def test_cpp_drives_python_robot_without_gil(in_thread):
    robot = KinematicRobot()
    n = 25
    out = _core._drive_robot_for_test(robot, n, in_thread=in_thread)
    assert out["observations"] == n
    assert out["moves_ok"] == 2 * n
    assert out["pixels"] == n * 4 * 5
    assert out["depth_sum"] == pytest.approx(n * 20 * 0.25)
    final = out["final_pose"]
    ref = expected_final_pose(n)
    np.testing.assert_allclose(final.to_numpy(), ref.to_numpy(), atol=1e-9)
    # The default move_by went through the Python ee_pose and move_to.
    per_step = ["observe", "ee_pose", "move_to", "apply_twist", "set_gripper"]
    assert robot.calls == per_step * n + ["stop", "ee_pose"]
    assert robot.gripper == 0.0  # i = n - 1 = 24 is even
    if in_thread:
        assert threading.get_ident() not in robot.threads  # C++ called in from its own thread


def test_python_override_of_move_by_is_used_by_cpp():
    class Overridden(KinematicRobot):
        def move_by(self, displacement_ee):
            self._log("move_by")
            return _core.MoveResult.failure("blocked by a test")

    robot = Overridden()
    out = _core._drive_robot_for_test(robot, 3)
    assert out["moves_ok"] == 3  # only the twists succeed
    assert "move_to" not in robot.calls and robot.calls.count("move_by") == 3


def test_default_move_by_from_python():
    robot = KinematicRobot()
    d = g.Pose4(0.1, 0.02, -0.05, 0.3)
    start = robot.pose
    assert robot.move_by(d)
    assert robot.pose == g.apply_displacement(start, d)


def test_python_exception_propagates_through_cpp_thread():
    class Broken(KinematicRobot):
        def move_to(self, target_world):
            raise RuntimeError("arm fault 42")

    with pytest.raises(RuntimeError, match="arm fault 42"):
        _core._drive_robot_for_test(Broken(), 2)


def test_stop_never_raises(recwarn):
    class BadStop(KinematicRobot):
        def stop(self):
            raise RuntimeError("stop failed")

    robot = BadStop()
    unraisable = []
    import sys

    old = sys.unraisablehook
    sys.unraisablehook = unraisable.append
    try:
        out = _core._drive_robot_for_test(robot, 1)
    finally:
        sys.unraisablehook = old
    assert out["observations"] == 1
    assert len(unraisable) == 1 and "stop failed" in str(unraisable[0].exc_value)


def test_missing_method_and_bad_observation_are_clear_errors():
    class Incomplete(_core.Robot):
        def ee_pose(self):
            return g.Pose4()

    with pytest.raises(RuntimeError, match=r'pure virtual function "Robot::observe"'):
        _core._drive_robot_for_test(Incomplete(), 1)

    class NanDepth(KinematicRobot):
        def observe(self):
            depth = np.zeros((2, 2), np.float32)
            depth[1, 0] = np.nan
            return _core.RgbdImage(np.zeros((2, 2, 3), np.uint8), depth)

    with pytest.raises(ValueError, match=r"observe\(\) of the Python driver: depth\[1, 0\]"):
        _core._drive_robot_for_test(NanDepth(), 1)

    class WrongType(KinematicRobot):
        def ee_pose(self):
            return (0.0, 0.0, 0.0, 0.0)

    with pytest.raises(
        TypeError,
        match=r"Robot.ee_pose\(\) of the Python driver must return rarbot._core.Pose4, got tuple",
    ):
        _core._drive_robot_for_test(WrongType(), 0)

    class ForgotReturn(KinematicRobot):
        def move_to(self, target_world):
            self.pose = target_world

    with pytest.raises(
        TypeError,
        match=r"move_to\(\) of the Python driver must return rarbot._core.MoveResult, got NoneType",
    ):
        _core._drive_robot_for_test(ForgotReturn(), 1)


def test_cpp_owner_keeps_python_driver_alive():
    holder = _core._RobotHolderForTest(KinematicRobot())
    gc.collect()
    out = holder.drive(3)
    assert out["observations"] == 3


def test_rgbd_image_round_trip_and_checks():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (6, 9, 3), dtype=np.uint8)
    depth = rng.uniform(0.1, 2.0, (6, 9))  # float64 is converted to float32
    image = _core.RgbdImage(rgb, depth)
    assert (image.height, image.width) == (6, 9) and not image.empty()
    np.testing.assert_array_equal(image.rgb, rgb)
    assert image.rgb.dtype == np.uint8 and image.depth.dtype == np.float32
    np.testing.assert_array_equal(image.depth, depth.astype(np.float32))
    np.testing.assert_array_equal(_core.RgbdImage(rgb[:, ::2], depth[:, ::2]).rgb, rgb[:, ::2])
    again = pickle.loads(pickle.dumps(image))
    np.testing.assert_array_equal(again.rgb, rgb)
    assert repr(image) == "RgbdImage(height=6, width=9)"
    assert _core.RgbdImage().empty()
    with pytest.raises(
        ValueError, match=r"RgbdImage: rgb: expected shape \(H, W, 3\), got \(6, 9\)"
    ):
        _core.RgbdImage(depth, depth)
    with pytest.raises(ValueError, match=r"RgbdImage: rgb: expected dtype uint8"):
        _core.RgbdImage(rgb.astype(np.float32), depth)
    with pytest.raises(
        ValueError, match=r"RgbdImage: depth: expected shape \(6, 9\) \(H, W of rgb\), got \(9, 6\)"
    ):
        _core.RgbdImage(rgb, depth.T)
    with pytest.raises(ValueError, match=r"RgbdImage: depth: expected a float dtype"):
        _core.RgbdImage(rgb, np.zeros((6, 9), np.uint16))
    with pytest.raises(ValueError, match=r"expected a non-empty RGB-D image"):
        _core.check_observation(_core.RgbdImage(), "camera")


def test_move_result_and_intrinsics():
    ok, bad = _core.MoveResult.success(), _core.MoveResult.failure("outside the workspace")
    assert ok and not bad and bad.reason == "outside the workspace"
    assert repr(ok) == "MoveResult(ok=True)"
    assert repr(bad) == "MoveResult(ok=False, reason='outside the workspace')"
    assert _core.MoveResult(False, "x") == _core.MoveResult.failure("x")
    r = _core.validate_pose4(g.Pose4(0.0, float("inf")), "goal")
    assert not r and r.reason.startswith("goal: expected finite x, y, z, theta")
    cam = _core.CameraIntrinsics()
    assert (cam.height, cam.width, cam.fovy_deg) == (128, 128, 42.0)
    assert repr(cam) == "CameraIntrinsics(height=128, width=128, fovy_deg=42.0)"
    with pytest.raises(ValueError, match="fovy_deg"):
        _core.CameraIntrinsics(fovy_deg=200.0)
