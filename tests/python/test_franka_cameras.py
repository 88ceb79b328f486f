"""The Franka driver's parts that need no arm: the RealSense camera on recorded frames (a
stand-in pyrealsense2 module plays frames this test writes, so the whole RealSenseCamera
runs: streams, depth scale, alignment to colour, colour intrinsics, BGR -> RGB), the scene
process's wire format, its grasp check and hand-camera geometry (against rarbot's own wrist
camera), and the scene spec's refusal of non-grasp objects."""

from __future__ import annotations

import importlib.util
import math
import socket
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rarbot import _core, geometry
from rarbot.robots.franka import _ipc
from rarbot.robots.franka.cameras import (
    RealSenseCamera,
    RealSenseConfig,
    camera_model_from_intrinsics,
    realsense_to_rgbd,
)

FRANKA_DIR = Path(__file__).resolve().parents[2] / "python" / "rarbot" / "robots" / "franka"


def recorded_frames(path: Path, n: int = 3, h: int = 48, w: int = 64) -> dict[str, np.ndarray]:
    """Writes n frames as a RealSense D435 gives them (bgr8 colour, z16 depth aligned to
    colour, 1 mm units) plus the colour intrinsics, and returns what was written."""
    rng = np.random.default_rng(0)
    bgr = rng.integers(0, 256, (n, h, w, 3), dtype=np.uint8)
    z16 = rng.integers(300, 2000, (n, h, w), dtype=np.uint16)
    z16[:, :4, :4] = 0  # no return
    np.savez(
        path,
        bgr=bgr,
        z16=z16,
        depth_scale=np.float64(0.001),
        intrinsics=np.array([w, h, 61.5, 61.0, 31.7, 23.9]),
        timestamps_ms=np.arange(n) * 33.3,
    )
    return dict(np.load(path))


class FakeRealSense:
    """Enough of pyrealsense2 for RealSenseCamera, playing a recording."""

    def __init__(self, recording: Path) -> None:
        self.data = dict(np.load(recording))
        self.stream = SimpleNamespace(depth="depth", color="color")
        self.format = SimpleNamespace(z16="z16", bgr8="bgr8")
        self.enabled: list[tuple] = []
        self.aligned_to: list[str] = []
        self.stopped = False
        self.index = 0
        rs = self

        class Frame:
            def __init__(self, array: np.ndarray, t: float) -> None:
                self.array, self.t = array, t

            def get_data(self) -> np.ndarray:
                return self.array

            def get_timestamp(self) -> float:
                return self.t

            def __bool__(self) -> bool:
                return True

        class FrameSet:
            def __init__(self, i: int) -> None:
                self.i = i
                self.aligned = False

            def get_depth_frame(self) -> Frame:
                if not self.aligned:
                    raise AssertionError("depth read before rs.align(rs.stream.color)")
                return Frame(rs.data["z16"][self.i], rs.data["timestamps_ms"][self.i])

            def get_color_frame(self) -> Frame:
                return Frame(rs.data["bgr"][self.i], rs.data["timestamps_ms"][self.i])

        class Pipeline:
            def start(self, cfg: object) -> object:
                w, h, fx, fy, ppx, ppy = rs.data["intrinsics"]
                intr = SimpleNamespace(width=w, height=h, fx=fx, fy=fy, ppx=ppx, ppy=ppy)
                sensor = SimpleNamespace(get_depth_scale=lambda: float(rs.data["depth_scale"]))
                device = SimpleNamespace(first_depth_sensor=lambda: sensor)
                video = SimpleNamespace(get_intrinsics=lambda: intr)
                stream = SimpleNamespace(as_video_stream_profile=lambda: video)
                return SimpleNamespace(
                    get_device=lambda: device,
                    get_stream=lambda which: stream if which == "color" else None,
                )

            def wait_for_frames(self, timeout_ms: int) -> FrameSet:
                frames = FrameSet(rs.index % len(rs.data["bgr"]))
                rs.index += 1
                return frames

            def stop(self) -> None:
                rs.stopped = True

        class Config:
            def enable_stream(self, *args: object) -> None:
                rs.enabled.append(args)

            def enable_device(self, serial: str) -> None:
                rs.enabled.append(("device", serial))

        class Align:
            def __init__(self, to: str) -> None:
                rs.aligned_to.append(to)

            def process(self, frames: FrameSet) -> FrameSet:
                frames.aligned = True
                return frames

        self.pipeline, self.config, self.align = Pipeline, Config, Align


def test_realsense_camera_on_recorded_frames(tmp_path):
    recording = tmp_path / "d435.npz"
    written = recorded_frames(recording)
    rs = FakeRealSense(recording)
    camera = RealSenseCamera(
        RealSenseConfig(serial="123", width=64, height=48, offset_in_e=(0.0, 0.065, 0.0)), rs=rs
    )
    camera.connect()
    assert ("device", "123") in rs.enabled
    assert ("depth", 64, 48, "z16", 30) in rs.enabled and (
        "color",
        64,
        48,
        "bgr8",
        30,
    ) in rs.enabled
    assert rs.aligned_to == ["color"]  # depth aligned to colour, not the other way
    assert camera.depth_unit_m == 0.001
    for i in range(3):
        frame = camera.capture()
        assert frame.rgb.dtype == np.uint8 and frame.rgb.shape == (48, 64, 3)
        np.testing.assert_array_equal(frame.rgb, written["bgr"][i][:, :, ::-1])  # BGR -> RGB
        assert frame.depth.dtype == np.float32
        np.testing.assert_allclose(frame.depth, written["z16"][i] * 0.001, rtol=1e-6)
        assert (frame.depth[:4, :4] == 0).all()  # no return stays 0
        assert frame.time_s == pytest.approx(written["timestamps_ms"][i] / 1000)
    model = camera.camera_model()
    assert (model.height, model.width) == (48, 64)
    assert (model.fx, model.fy, model.cx, model.cy) == (61.5, 61.0, 31.7, 23.9)
    assert model.offset_y_m == 0.065
    image = _core.RgbdImage(frame.rgb, frame.depth)  # what observe() returns
    _core.check_observation(image, "realsense test")
    camera.close()
    assert rs.stopped


def test_realsense_conversion_refuses_bad_frames():
    bgr = np.zeros((4, 6, 3), np.uint8)
    with pytest.raises(ValueError, match="z16 uint16"):
        realsense_to_rgbd(bgr, np.zeros((4, 6), np.float32), 0.001)
    with pytest.raises(ValueError, match="aligned to colour"):
        realsense_to_rgbd(bgr, np.zeros((5, 6), np.uint16), 0.001)
    with pytest.raises(ValueError, match="bgr8"):
        realsense_to_rgbd(np.zeros((4, 6), np.uint8), np.zeros((4, 6), np.uint16), 0.001)
    with pytest.raises(ValueError, match="depth_scale"):
        realsense_to_rgbd(bgr, np.zeros((4, 6), np.uint16), 0.0)
    intr = SimpleNamespace(width=6, height=4, fx=5.0, fy=5.0, ppx=3.0, ppy=2.0)
    assert camera_model_from_intrinsics(intr, (0.01, 0.02, 0.0)).offset_x_m == 0.01


def test_realsense_without_sdk_names_the_package(monkeypatch):
    if importlib.util.find_spec("pyrealsense2") is not None:
        pytest.skip("pyrealsense2 is installed here")
    with pytest.raises(ImportError, match="pip install pyrealsense2"):
        RealSenseCamera().connect()


def test_ipc_round_trip_and_bad_peer():
    a, b = socket.socketpair()
    with a, b:
        payload = bytes(range(256)) * 1000
        threading.Thread(
            target=_ipc.send_message, args=(a, {"op": "render", "x": 1}, payload)
        ).start()
        header, got = _ipc.recv_message(b)
        assert header["op"] == "render" and header["nbytes"] == len(payload) and got == payload
        a.sendall(b"\xff\xff\xff\xff")
        with pytest.raises(_ipc.IpcError, match="not this protocol"):
            _ipc.recv_message(b)
    with pytest.raises(ValueError, match="HOST:PORT"):
        _ipc.split_address("localhost", "--camera-address")


def _scene_module():
    """scene_server.py by path, as the scene process runs it (it imports no rarbot)."""
    sys.path.insert(0, str(FRANKA_DIR))
    try:
        spec = importlib.util.spec_from_file_location(
            "franka_scene_server", FRANKA_DIR / "scene_server.py"
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # its dataclasses look their module up there
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(FRANKA_DIR))
    return module


def test_grasp_monitor_needs_height_and_hold():
    scene = _scene_module()
    assert "mujoco" not in sys.modules  # loading it by path brings no MuJoCo in (lazy imports)
    m = scene.GraspMonitor(lift_height_m=0.10, hold_time_s=2.0)
    m.reset(rest_z=0.02)
    for i in range(1000):  # lifted 0.12 m for 1 s: not yet
        m.update(i * 0.001, 0.14)
    assert not m.outcome(1.0)["success"] and 0.5 < m.outcome(1.0)["progress"] < 1.0
    for i in range(1000, 2100):
        m.update(i * 0.001, 0.14)
    assert m.outcome(2.1)["success"]
    m.update(2.2, 0.05)  # dropped: the hold starts again
    out = m.outcome(2.2)
    assert not out["success"] and "lifted 0.030 m" in out["detail"]


def test_scene_camera_sits_where_rarbot_puts_the_wrist_camera():
    """The MuJoCo camera on the FR3 hand, taken through the driver's frames (TCP -> E), is
    rarbot's wrist camera: at wrist_camera_position(ee) and looking along +z_E."""
    scene = _scene_module()
    offset = tuple(float(v) for v in _core.WorldConfig().wrist_camera_offset)
    pos_in_hand, rot_in_hand = scene.camera_in_hand(offset)
    ee = _core.Pose4(0.05, -0.02, 0.4, 0.7)
    T_WE = geometry.end_effector_to_se3(ee)
    # hand -> TCP is 0.1034 m along z; TCP -> E as the driver has it.
    TCP_T_E = geometry.yaw_frame_to_se3(
        _core.Pose4(0.0, 0.0, -_ipc.E_ABOVE_TCP_M, _ipc.E_YAW_IN_TCP)
    )
    T_W_hand = T_WE @ np.linalg.inv(TCP_T_E)
    T_W_hand[:3, 3] -= T_W_hand[:3, :3] @ np.array([0.0, 0.0, _ipc.TCP_IN_HAND_M])
    cam_world = T_W_hand[:3, :3] @ pos_in_hand + T_W_hand[:3, 3]
    np.testing.assert_allclose(cam_world, _core.wrist_camera_position(ee), atol=1e-9)
    looks_along = -(T_W_hand[:3, :3] @ rot_in_hand)[:, 2]  # MuJoCo cameras look along -z
    np.testing.assert_allclose(looks_along, T_WE[:3, 2], atol=1e-9)
    assert math.isclose(looks_along[2], -1.0, abs_tol=1e-9)  # down


def test_scene_spec_is_grasp_only():
    from rarbot.robots.franka.scene_spec import build_scene_spec

    with pytest.raises(ValueError, match="task 'pour'.*grasp"):
        build_scene_spec("mug_train_0", placement_seeds=0)
    spec = build_scene_spec("box_train_0", placement_seeds=2)
    assert spec.object_task == "grasp" and len(spec.placements) == 2
    assert spec.start_pose[2] == pytest.approx(0.70)
