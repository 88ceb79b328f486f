"""The Franka driver (rarbot.robots.franka) against franky-sim, on loopback only: the test starts
`rarbot robot franka-sim` (the FR3 scene in its own process, on a random 127.x.y.z so that two
runs never share libfranka's fixed ports) and kills it at the end.

Checked: connect and pose (gripper down, the scene's start), the wrist camera, a move within
2 mm of its target, the workspace refusal, a streamed twist replay within 5 mm of the integral
of its twists, gripper open / close, stop() mid-motion, a scripted grasp judged by the scene,
the served driver through `rarbot robot serve --driver franka`, and connection loss (the scene
killed mid-motion) as a named failure. franky and franky-sim are required
(requirements/franka.txt): without them the module fails, it does not skip."""

from __future__ import annotations

import importlib.util
import math
import os
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from rarbot import _core, geometry

MISSING = [m for m in ("franky", "franky_sim", "mujoco") if importlib.util.find_spec(m) is None]
if MISSING:
    pytest.fail(
        f"test_franka_driver: {MISSING} not installed; run `.venv/bin/pip install -r "
        f"requirements/franka.txt` (scripts/setup_venv.sh does)",
        pytrace=False,
    )

from rarbot.robots.franka.cameras import SimWristCamera  # noqa: E402
from rarbot.robots.franka.driver import (  # noqa: E402
    WRIST_LIMIT_RAD,
    FrankaConfig,
    FrankaDriver,
    FrankaError,
    FrankaSimDriver,
    make_franka_driver,
)

OBJECT = "can_train_0"
START_TIMEOUT_S = 120.0
READY = "rarbot robot franka-sim: robot "


def _loopback_host() -> str:
    rng = random.Random(os.getpid() ^ time.time_ns())
    return f"127.{rng.randint(1, 254)}.{rng.randint(0, 255)}.{rng.randint(1, 254)}"


class Scene:
    """A `rarbot robot franka-sim` child process: its FCI host and camera address."""

    def __init__(self) -> None:
        self.host = _loopback_host()
        cmd = [
            sys.executable,
            "-m",
            "rarbot.cli",
            "robot",
            "franka-sim",
            "--object",
            OBJECT,
            "--hostname",
            self.host,
            "--camera-port",
            "0",
            "--placements",
            "4",
        ]
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1
        )
        self.lines: list[str] = []
        deadline = time.monotonic() + START_TIMEOUT_S
        line = ""
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            if line.startswith(READY):
                break
        if not line.startswith(READY):
            self.kill()
            pytest.fail(f"franka-sim did not start: {''.join(self.lines)[-2000:]}", pytrace=False)
        self.camera_address = line.split("camera ")[1].split(",")[0]
        # Keep draining its output so a full pipe never blocks the scene.
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)

    def kill(self, sig: int = signal.SIGTERM) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=15)


@pytest.fixture(scope="module")
def scene():
    s = Scene()
    yield s
    s.kill()


def _driver(scene: Scene) -> FrankaSimDriver:
    # Faster than the real-arm default (0.15): the simulated arm is alone on its table.
    config = FrankaConfig(robot_ip=scene.host, dynamics_factor=0.5)
    driver = make_franka_driver(config, SimWristCamera(scene.camera_address))
    driver.connect()
    return driver


@pytest.fixture(scope="module")
def driver(scene):
    d = _driver(scene)
    yield d
    d.disconnect()


def start_pose(driver) -> _core.Pose4:
    return _core.Pose4(*driver.camera.scene_info["start_pose"])


def go_start(driver) -> None:
    result = driver.move_to(start_pose(driver))
    assert result.ok, result.reason


def test_connect_pose_and_info(driver):
    assert isinstance(driver, FrankaSimDriver)
    assert driver.tilt_deg() < 1.0
    driver.check_pointing_down()
    p = driver.ee_pose()
    s = start_pose(driver)
    # The scene's home posture is a few cm from rarbot's start pose, at yaw 0.
    assert abs(p.z - s.z) < 0.03 and abs(p.theta) < 0.05, p
    t0 = driver.now()
    time.sleep(0.05)
    assert driver.now() > t0
    info = driver.info()
    assert info.driver == "franka"
    assert (info.image_height, info.image_width) == (128, 128)
    assert info.camera is not None and abs(info.camera.offset_y_m - 0.07) < 1e-9
    assert info.workspace_min is not None and info.workspace_max is not None
    assert info.max_linear_speed <= 0.5 and info.max_angular_speed <= 3.0  # the runtime's limits
    assert info.max_yaw_turn == WRIST_LIMIT_RAD
    assert "gripper" in info.capabilities and "episode_control" in info.capabilities
    assert driver.has_episode_control()


def test_the_stated_yaw_turn_is_what_the_wrist_model_reaches_from_q7_zero(monkeypatch):
    """No scene: the driver unconnected, its joints and pose stubbed. info() states the wrist's
    half range; from a pose with q7 = 0 every turn within it passes _wrist_waypoints' check both
    ways and one past it does not. From q7 = -0.785 (franky-sim's home at yaw 0) one side has
    only WRIST_LIMIT_RAD - 0.785: the stated figure is the best case, as info() says."""
    from types import SimpleNamespace

    driver = FrankaDriver(FrankaConfig())
    assert driver.info().max_yaw_turn == WRIST_LIMIT_RAD
    here = _core.Pose4(0.45, 0.0, 0.3, 0.2)  # the targets below: same place, so no azimuth change
    monkeypatch.setattr(driver, "ee_pose", lambda: here)

    def reached(q7: float, turn: float) -> bool:
        state = SimpleNamespace(q=[0.0] * 6 + [q7])
        monkeypatch.setattr(driver, "_require", lambda: SimpleNamespace(state=state))
        target = _core.Pose4(here.x, here.y, here.z, geometry.wrap_angle(here.theta + turn))
        try:
            driver._wrist_waypoints(target)
            return True
        except FrankaError as exc:
            assert "unreachable: yaw" in str(exc)
            return False

    w = WRIST_LIMIT_RAD
    for turn in (-w + 1e-6, -1.0, 1.0, w - 1e-6):
        assert reached(0.0, turn), turn
    for turn in (-w - 0.02, w + 0.02):
        assert not reached(0.0, turn), turn
    assert reached(-0.785, -w + 1e-6) and reached(-0.785, w - 0.785 - 0.01)
    assert not reached(-0.785, w - 0.785 + 0.01)


def test_observe_renders_metric_depth(driver):
    go_start(driver)
    image = driver.observe()
    rgb, depth = np.asarray(image.rgb), np.asarray(image.depth)
    assert rgb.shape == (128, 128, 3) and rgb.dtype == np.uint8
    assert depth.shape == (128, 128) and depth.dtype == np.float32
    # The camera is 0.70 m above the table at the start pose, looking down.
    centre = float(np.median(depth[48:80, 48:80]))
    assert 0.55 < centre < 0.75, centre
    assert rgb.std() > 5  # a scene, not a blank frame


def test_move_within_2mm_and_workspace(driver):
    go_start(driver)
    target = _core.Pose4(0.06, -0.04, 0.40, 0.5)
    result = driver.move_to(target)
    assert result.ok, result.reason
    reached = driver.ee_pose()
    error = np.linalg.norm(reached.translation() - target.translation())
    assert error < 0.002, f"{error * 1000:.2f} mm"
    assert abs(geometry.wrap_angle(reached.theta - target.theta)) < 0.01
    # move_by: a displacement in the yaw frame.
    result = driver.move_by(_core.Pose4(0.02, 0.0, 0.0, 0.0))
    assert result.ok, result.reason
    moved = driver.ee_pose()
    expected = geometry.apply_displacement(reached, _core.Pose4(0.02, 0.0, 0.0, 0.0))
    assert np.linalg.norm(moved.translation() - expected.translation()) < 0.002
    refused = driver.move_to(_core.Pose4(0.0, 0.0, 1.5, 0.0))
    assert not refused.ok and "outside the workspace" in refused.reason


def test_twist_replay_matches_its_integral(driver):
    go_start(driver)
    assert driver.move_to(_core.Pose4(0.0, 0.07, 0.50, 0.0)).ok
    dt, n, still = 0.01, 100, 10
    T = driver.pose_matrix()
    worst = 0.0
    for k in range(n + still):
        s = k * dt
        # A demonstration's twists end at rest: the last `still` ones are zero.
        twist = (
            geometry.Twist(
                v=(0.05 * math.sin(2 * s), 0.04 * math.cos(3 * s), -0.02), w=(0.0, 0.0, 0.4)
            )
            if k < n
            else geometry.Twist()
        )
        result = driver.apply_twist(twist, dt)
        assert result.ok, result.reason
        T = geometry.integrate_twist(T, twist, dt)
        if k % 10 == 9:  # along the way, not only at the end
            worst = max(worst, float(np.linalg.norm(driver.pose_matrix()[:3, 3] - T[:3, 3])))
    time.sleep(0.3)  # the last twist's overlap, then the stop
    end = driver.pose_matrix()
    error = float(np.linalg.norm(end[:3, 3] - T[:3, 3]))
    yaw = geometry.wrap_angle(
        geometry.end_effector_from_se3(end).theta - geometry.end_effector_from_se3(T).theta
    )
    assert error < 0.005 and worst < 0.005, (
        f"end {error * 1000:.2f} mm, worst {worst * 1000:.2f} mm"
    )
    assert abs(yaw) < 0.02, yaw
    assert driver.move_to(start_pose(driver)).ok  # a pose motion right after a stream


def test_gripper_open_close(driver):
    driver.set_gripper(1.0)
    assert driver.gripper_command() > 0.9
    closed = driver.gripper_state()  # closed on nothing: sensed, not holding, fingers together
    assert closed.known and not closed.holding and closed.width_m < 0.01, closed
    driver.set_gripper(0.0)
    assert driver.gripper_command() < 0.1
    opened = driver.gripper_state()
    assert opened.known and not opened.holding and opened.width_m > 0.07, opened
    assert "gripper_state" in driver.info().capabilities


def test_stop_mid_motion(driver):
    go_start(driver)
    target = _core.Pose4(-0.2, -0.2, 0.15, 0.0)
    out: dict[str, object] = {}
    mover = threading.Thread(target=lambda: out.setdefault("r", driver.move_to(target)))
    mover.start()
    time.sleep(0.4)
    t0 = time.monotonic()
    driver.stop()
    mover.join(timeout=10)
    assert not mover.is_alive()
    assert time.monotonic() - t0 < 2.0
    result = out["r"]
    assert not result.ok and result.reason.startswith("stopped"), result.reason
    p1 = driver.ee_pose()
    assert np.linalg.norm(p1.translation() - target.translation()) > 0.05
    time.sleep(0.3)
    assert np.linalg.norm(driver.ee_pose().translation() - p1.translation()) < 0.002  # at rest
    go_start(driver)  # and it moves again


def test_reset_and_scripted_grasp_judged(driver):
    spec = _core.catalog_object(OBJECT)
    params = dict(spec.params)
    driver.reset_episode(2)
    state, _ = driver.camera.request({"op": "state"})
    x, y, _ = state["object_position"]
    placement = driver.camera.request({"op": "info"})[0]  # the scene is alive and answering
    assert placement["object_name"] == OBJECT
    outcome = driver.judge_episode(False, 0.0)
    assert not outcome.success and outcome.object == OBJECT and outcome.task == "grasp"
    # The catalog's grasp: fingertips at grasp_z, E (the finger base) 0.05 m above them.
    z = params["grasp_z"] + 0.05
    for p in ((x, y, z + 0.15), (x, y, z)):
        result = driver.move_to(_core.Pose4(*p, 0.0))
        assert result.ok, result.reason
    driver.set_gripper(1.0)
    assert driver.move_to(_core.Pose4(x, y, z + 0.16, 0.0)).ok
    outcome = driver.judge_episode(True, 2.5)
    assert outcome.success, outcome.detail
    driver.reset_episode(0)  # opens, back to the start, the object placed again
    assert driver.gripper_command() < 0.1


def test_teach_mode_hand_follow(driver):
    if not hasattr(_core, "TeachSample"):
        pytest.skip("rarbot._core predates teach mode (TeachSample): rebuild with `make build`")
    go_start(driver)
    driver.set_teach_mode(True)
    try:
        refused = driver.move_to(start_pose(driver))
        assert not refused.ok and "teach mode" in refused.reason
        T = driver.pose_matrix()
        target = T.copy()
        target[:3, 3] += (0.03, 0.0, -0.05)
        for _ in range(30):
            driver.hand_follow(target, 0.0, 0.02)
        driver.press_button()
        sample = driver.read_teach()
        assert np.linalg.norm(sample.pose[:3, 3] - target[:3, 3]) < 0.005
        assert sample.button and 0.0 <= sample.gripper <= 1.0
    finally:
        driver.set_teach_mode(False)
    assert "teach_mode" in driver.info().capabilities


def test_scripted_hand_teaches_a_judged_grasp(driver):
    """The scene's scripted person (what SimControl.Hand plays on the FR3): to b^W at a
    person's pace, then the catalog's grasp through hand_follow; teach mode records the
    commanded gripper, and the scene judges the lift."""
    if not hasattr(_core, "TeachSample"):
        pytest.skip("rarbot._core predates teach mode (TeachSample): rebuild with `make build`")
    driver.reset_episode(1)
    state, _ = driver.camera.request({"op": "state"})
    obj = _core.Pose4(*state["object_position"], state["object_yaw"])
    b = geometry.apply_displacement(
        obj, _core.Pose4(*driver.camera.scene_info["bottleneck_in_object"])
    )
    driver.set_teach_mode(True)
    try:
        ok, reason, steps, seconds = driver.scripted_hand("bottleneck", 1.0)
        assert ok, reason
        assert steps >= 20 and seconds >= 1.0
        p = driver.ee_pose()
        assert np.linalg.norm(p.translation() - b.translation()) < 0.005, (p, b)
        assert abs(geometry.wrap_angle(p.theta - b.theta)) < 0.02
        assert driver.read_teach().gripper == 0.0
        ok, reason, steps, seconds = driver.scripted_hand("demonstrate", 1.0)
        assert ok, reason
        assert steps == 130  # 6.5 s of plan at 50 ms
        # Closed on the can: the command (1), not the opening the fingers measure.
        assert driver.read_teach().gripper == 1.0 and driver.gripper_command() < 0.5
    finally:
        driver.set_teach_mode(False)
    outcome = driver.judge_episode(True, 1.0)
    assert outcome.success, outcome.detail
    driver.reset_episode(0)


def test_served_over_grpc(driver, scene):
    """`rarbot robot serve --driver franka` on the same scene, driven by rarbot's C++ client."""
    driver.disconnect()  # libfranka serves one client at a time
    try:
        _serve_and_drive(scene)
    finally:
        driver.connect()
    go_start(driver)


def _serve_and_drive(scene: Scene) -> None:
    from rarbot.robots import connect

    cmd = [
        sys.executable,
        "-m",
        "rarbot.cli",
        "robot",
        "serve",
        "--driver",
        "franka",
        "--robot-ip",
        scene.host,
        "--camera",
        "sim",
        "--camera-address",
        scene.camera_address,
        "--address",
        "127.0.0.1:0",
    ]
    server = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line, seen = "", []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = server.stdout.readline()
            seen.append(line)
            if not line or "listening on" in line:
                break
        assert "listening on" in line, "".join(seen)
        address = line.split("listening on ")[1].split(" ")[0]
        robot = connect(f"grpc://{address}")
        info = robot.info()
        assert info.driver == "franka" and info.has("episode_control")
        p = robot.ee_pose()
        target = _core.Pose4(p.x + 0.02, p.y, p.z - 0.02, p.theta)
        assert robot.move_to(target).ok
        assert np.linalg.norm(robot.ee_pose().translation() - target.translation()) < 0.002
        assert robot.observe().rgb.shape == (128, 128, 3)
        assert robot.judge_episode(False, 0.0).task == "grasp"
        del robot
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait(timeout=15)


def test_connection_loss_is_a_named_failure(driver, scene):
    """Last: kills the scene while a move runs."""
    go_start(driver)
    out: dict[str, object] = {}
    target = _core.Pose4(-0.2, 0.2, 0.15, 0.0)
    mover = threading.Thread(target=lambda: out.setdefault("r", driver.move_to(target)))
    mover.start()
    time.sleep(0.4)
    scene.kill(signal.SIGKILL)
    mover.join(timeout=30)
    assert not mover.is_alive()
    result = out["r"]
    assert not result.ok and result.reason.startswith("connection lost"), result.reason
    again = driver.move_to(start_pose(driver))  # every later motion fails at once, named
    assert not again.ok and again.reason.startswith("connection lost")
    twist = driver.apply_twist(geometry.Twist(v=(0.01, 0, 0)), 0.01)
    assert not twist.ok and twist.reason.startswith("connection lost")
    with pytest.raises(FrankaError, match="connection lost"):
        driver.ee_pose()
    driver.stop()  # never throws
    assert math.isfinite(driver.now())
