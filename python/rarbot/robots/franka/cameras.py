"""Wrist cameras for arm drivers, behind one small interface (``Camera``): RGB uint8 (H, W, 3),
depth float32 (H, W) in metres (0 = no return) and a pinhole model as ``_core.CameraModel``.

- ``RealSenseCamera``: an Intel RealSense through ``pyrealsense2`` (depth aligned to colour,
  z16 times the depth scale, the colour stream's intrinsics, BGR -> RGB). The conversions are
  the pure functions ``realsense_to_rgbd`` and ``camera_model_from_intrinsics``, and the
  SDK module is a constructor argument, so tests run the whole class on recorded frames with a
  stand-in module (tests/python/test_franka_cameras.py) where no camera or SDK is present.
- ``SimWristCamera``: the camera of the ``rarbot robot franka-sim`` scene, over its loopback
  socket (``_ipc.py``).

Nothing here imports ``mujoco``: the driver process loads ``rarbot._core``."""

from __future__ import annotations

import socket
import threading
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from rarbot.robots.franka import _ipc


@dataclass
class Frame:
    """One RGB-D frame: rgb uint8 (H, W, 3), depth float32 (H, W) metres, 0 = no return."""

    rgb: np.ndarray
    depth: np.ndarray
    time_s: float = 0.0


class Camera(Protocol):
    """What an arm driver needs from its wrist camera."""

    driver: str
    depth_unit_m: float  # the sensor's native depth unit (observations are always metres)

    def connect(self) -> None: ...
    def close(self) -> None: ...
    def capture(self) -> Frame: ...
    def camera_model(self) -> Any:  # _core.CameraModel | None
        ...


def realsense_to_rgbd(bgr: Any, z16: Any, depth_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(rgb uint8 (H, W, 3), depth float32 metres (H, W)) from a RealSense colour frame in bgr8
    and its depth frame in z16 aligned to colour. 0 stays 0 (no return); `depth_scale` is
    metres per z16 unit (``first_depth_sensor().get_depth_scale()``, 0.001 on a D435)."""
    bgr = np.asarray(bgr)
    z16 = np.asarray(z16)
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8:
        raise ValueError(
            f"realsense colour: expected bgr8 uint8 (H, W, 3), got {bgr.dtype} {bgr.shape}"
        )
    if z16.shape != bgr.shape[:2] or z16.dtype != np.uint16:
        raise ValueError(
            f"realsense depth: expected z16 uint16 {bgr.shape[:2]} (aligned to colour), "
            f"got {z16.dtype} {z16.shape}"
        )
    if not (np.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"realsense depth_scale: expected metres per unit > 0, got {depth_scale}")
    rgb = np.ascontiguousarray(bgr[:, :, ::-1])
    depth = z16.astype(np.float32) * np.float32(depth_scale)
    return rgb, depth


def camera_model_from_intrinsics(intrinsics: Any, offset_in_e: tuple[float, float, float]) -> Any:
    """A ``_core.CameraModel`` from rs.intrinsics (fx, fy, ppx, ppy, width, height) and the
    optical centre's offset in the end-effector frame (x, y used: the yaw-frame offset)."""
    from rarbot import _core

    return _core.CameraModel(
        int(intrinsics.height),
        int(intrinsics.width),
        float(intrinsics.fx),
        float(intrinsics.fy),
        float(intrinsics.ppx),
        float(intrinsics.ppy),
        float(offset_in_e[0]),
        float(offset_in_e[1]),
    )


@dataclass
class RealSenseConfig:
    serial: str = ""  # empty: the first device
    width: int = 640
    height: int = 480
    fps: int = 30
    offset_in_e: tuple[float, float, float] = (0.0, 0.0, 0.0)  # optical centre in E (m)
    timeout_ms: int = 2000


class RealSenseCamera:
    """An Intel RealSense (D400 series) as a wrist camera. `rs`: the pyrealsense2 module
    (default: imported on connect; tests pass a stand-in that plays recorded frames)."""

    driver = "realsense"

    def __init__(self, config: RealSenseConfig | None = None, rs: Any = None) -> None:
        self.config = config or RealSenseConfig()
        self._rs = rs
        self._pipeline: Any = None
        self._align: Any = None
        self._intrinsics: Any = None
        self.depth_unit_m = 0.0

    def connect(self) -> None:
        if self._rs is None:
            try:
                import pyrealsense2 as rs  # type: ignore[import-not-found]
            except ImportError as exc:
                raise ImportError(
                    "camera realsense: the pyrealsense2 package is missing "
                    "(pip install pyrealsense2; it is not in requirements/franka.txt)"
                ) from exc
            self._rs = rs
        rs, c = self._rs, self.config
        cfg = rs.config()
        if c.serial:
            cfg.enable_device(c.serial)
        cfg.enable_stream(rs.stream.depth, c.width, c.height, rs.format.z16, c.fps)
        cfg.enable_stream(rs.stream.color, c.width, c.height, rs.format.bgr8, c.fps)
        pipeline = rs.pipeline()
        profile = pipeline.start(cfg)
        self.depth_unit_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
        # After aligning depth to colour every depth pixel sits on a colour pixel, so the
        # colour stream's intrinsics are the model of both.
        self._intrinsics = (
            profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        )
        self._align = rs.align(rs.stream.color)
        self._pipeline = pipeline

    def close(self) -> None:
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            finally:
                self._pipeline = None

    def capture(self) -> Frame:
        if self._pipeline is None:
            raise RuntimeError("camera realsense: not connected (call connect() first)")
        frames = self._pipeline.wait_for_frames(self.config.timeout_ms)
        aligned = self._align.process(frames)
        depth, color = aligned.get_depth_frame(), aligned.get_color_frame()
        if not depth or not color:
            raise RuntimeError("camera realsense: a frame set without depth or colour")
        rgb, depth_m = realsense_to_rgbd(
            np.asanyarray(color.get_data()), np.asanyarray(depth.get_data()), self.depth_unit_m
        )
        return Frame(rgb, depth_m, float(color.get_timestamp()) / 1000.0)

    def camera_model(self) -> Any:
        if self._intrinsics is None:
            return None
        return camera_model_from_intrinsics(self._intrinsics, self.config.offset_in_e)


class SimWristCamera:
    """The franka-sim scene's wrist camera (and its episode control) over loopback TCP."""

    driver = "franka-sim"
    depth_unit_m = 0.0  # rendered depth is metric float

    def __init__(self, address: str, timeout_s: float = 30.0) -> None:
        self.address = address
        self.host, self.port = _ipc.split_address(address, "camera sim: --camera-address")
        self.timeout_s = timeout_s
        self._sock: socket.socket | None = None
        self._lock = threading.Lock()
        self.scene_info: dict[str, Any] = {}

    def connect(self) -> None:
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise ConnectionError(
                f"camera sim: cannot reach the franka-sim scene at {self.address} ({exc}); "
                f"start it with `rarbot robot franka-sim --object NAME`"
            ) from exc
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = sock
        self.scene_info = self.request({"op": "info"})[0]

    def close(self) -> None:
        with self._lock:
            if self._sock is not None:
                try:
                    self._sock.close()
                finally:
                    self._sock = None

    def request(self, header: dict[str, Any], timeout_s: float | None = None) -> tuple[dict, bytes]:
        with self._lock:
            if self._sock is None:
                raise ConnectionError(f"camera sim: not connected to {self.address}")
            self._sock.settimeout(timeout_s or self.timeout_s)
            try:
                _ipc.send_message(self._sock, header)
                reply, payload = _ipc.recv_message(self._sock)
            except (OSError, _ipc.IpcError) as exc:
                self._sock.close()
                self._sock = None
                raise ConnectionError(
                    f"camera sim: the franka-sim scene at {self.address} went away ({exc})"
                ) from exc
        if "error" in reply:
            raise RuntimeError(f"camera sim: {header.get('op')}: {reply['error']}")
        return reply, payload

    def capture(self) -> Frame:
        reply, payload = self.request({"op": "render"})
        h, w = int(reply["height"]), int(reply["width"])
        n_rgb = h * w * 3
        if len(payload) != n_rgb + h * w * 4:
            raise RuntimeError(
                f"camera sim: render: expected {n_rgb + h * w * 4} bytes for {h}x{w}, got "
                f"{len(payload)}"
            )
        rgb = np.frombuffer(payload, np.uint8, n_rgb).reshape(h, w, 3)
        depth = np.frombuffer(payload, "<f4", h * w, offset=n_rgb).reshape(h, w)
        return Frame(rgb.copy(), depth.astype(np.float32), float(reply["time_s"]))

    def camera_model(self) -> Any:
        from rarbot import _core

        i = self.scene_info
        off = i["camera_offset_in_e"]
        return _core.CameraModel.from_fovy(
            int(i["camera_height"]),
            int(i["camera_width"]),
            float(i["camera_fovy_deg"]),
            off[0],
            off[1],
        )
