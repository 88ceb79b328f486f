"""One demonstration of the memory buffer (paper Sec. III-C), as numpy arrays."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rarbot import constants as C
from rarbot.buffer.errors import InvalidValueError, ShapeError

MEMORY = "<memory>"


def _check_array(source: str, name: str, a: Any, dtype: np.dtype, shape: tuple) -> np.ndarray:
    """Checks type, dtype and shape (None in `shape` = any length) and returns the array."""
    if not isinstance(a, np.ndarray):
        raise ShapeError(source, name, f"a numpy array of {np.dtype(dtype).name}", type(a).__name__)
    if a.dtype != dtype:
        raise ShapeError(source, name, f"dtype {np.dtype(dtype).name}", a.dtype.name)
    if a.ndim != len(shape) or any(
        s is not None and s != g for s, g in zip(shape, a.shape, strict=False)
    ):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(source, name, f"shape {want}", a.shape)
    return a


def _check_finite(source: str, name: str, a: np.ndarray) -> None:
    if a.size and not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        raise InvalidValueError(
            source, name, "finite values", f"{a[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )


@dataclass
class Demonstration:
    """A demonstration: bottleneck, alignment observations with labels, replay trajectory.

    I observations of H x W RGB-D images, T replay steps. obs_label[i] is d^E_i, the displacement
    in the yaw frame of obs_pose[i] that reaches bottleneck_pose (see rarbot.geometry).
    """

    object_id: str
    object_class: str
    task: str
    split: str
    bottleneck_pose: np.ndarray  # (4,) float64, b^W = (x, y, z, theta)
    bottleneck_rgb: np.ndarray  # (H, W, 3) uint8
    bottleneck_depth: np.ndarray  # (H, W) float32, metres
    obs_rgb: np.ndarray  # (I, H, W, 3) uint8
    obs_depth: np.ndarray  # (I, H, W) float32
    obs_pose: np.ndarray  # (I, 4) float64, p_i^W
    obs_label: np.ndarray  # (I, 4) float64, d^E_i
    traj_twist: np.ndarray  # (T, 6) float64, (v, w) in the end-effector frame
    traj_gripper: np.ndarray  # (T,) float64 in [0, 1]
    dt: float = 1.0 / C.CONTROL_RATE_HZ
    attributes: dict = field(default_factory=dict)
    # The wrist observation before each step's twist (what the baselines BC and VINN learn
    # from), or None for both: recorded without them, or loaded with observations=False.
    traj_rgb: np.ndarray | None = None  # (T, H, W, 3) uint8
    traj_depth: np.ndarray | None = None  # (T, H, W) float32
    # The approach (A steps, optional): how the demonstrator reached b^W from where an episode
    # starts, recorded before the trajectory at its dt; not replayed, the baselines learn from
    # it. Recorded only with the trajectory's frames; loaded with observations=False, the twists
    # and gripper without the frames. None: no approach.
    approach_twist: np.ndarray | None = None  # (A, 6) float64
    approach_gripper: np.ndarray | None = None  # (A,) float64
    approach_rgb: np.ndarray | None = None  # (A, H, W, 3) uint8
    approach_depth: np.ndarray | None = None  # (A, H, W) float32

    @property
    def has_frames(self) -> bool:
        return self.traj_rgb is not None or self.traj_depth is not None

    @property
    def has_approach(self) -> bool:
        return any(
            a is not None
            for a in (
                self.approach_twist,
                self.approach_gripper,
                self.approach_rgb,
                self.approach_depth,
            )
        )

    @property
    def num_approach_steps(self) -> int:
        return 0 if self.approach_twist is None else int(self.approach_twist.shape[0])

    @property
    def image_size(self) -> tuple[int, int]:
        return int(self.bottleneck_rgb.shape[0]), int(self.bottleneck_rgb.shape[1])

    @property
    def num_observations(self) -> int:
        return int(self.obs_pose.shape[0])

    @property
    def num_steps(self) -> int:
        return int(self.traj_twist.shape[0])

    def attributes_json(self) -> str:
        return json.dumps(self.attributes, sort_keys=True)

    def validate(self, source: str = MEMORY, observations: bool = True) -> Demonstration:
        """Raises a BufferError subclass naming `source`, the first bad field and what it expected.

        observations=False checks a demonstration loaded without its observations (I = 0).
        """
        for name in ("object_id", "object_class", "task"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise InvalidValueError(source, name, "a non-empty string", repr(value))
        if self.split not in C.SPLITS:
            raise InvalidValueError(source, "split", f"one of {C.SPLITS}", repr(self.split))
        pose = _check_array(source, C.BOTTLENECK_POSE, self.bottleneck_pose, np.float64, (4,))
        _check_finite(source, C.BOTTLENECK_POSE, pose)
        rgb = _check_array(source, C.BOTTLENECK_RGB, self.bottleneck_rgb, np.uint8, (None, None, 3))
        h, w = rgb.shape[:2]
        if h < 1 or w < 1:
            raise ShapeError(source, C.BOTTLENECK_RGB, "an image of at least 1x1", rgb.shape)
        depth = _check_array(source, C.BOTTLENECK_DEPTH, self.bottleneck_depth, np.float32, (h, w))
        _check_finite(source, C.BOTTLENECK_DEPTH, depth)
        n = (
            self.obs_pose.shape[0]
            if isinstance(self.obs_pose, np.ndarray) and self.obs_pose.ndim
            else None
        )
        if observations and (n is None or n < 1):
            raise ShapeError(
                source,
                C.OBS_POSE,
                "shape (I, 4) with I >= 1",
                getattr(self.obs_pose, "shape", None),
            )
        if not observations:
            n = 0
        _check_array(source, C.OBS_RGB, self.obs_rgb, np.uint8, (n, h, w, 3))
        _check_finite(
            source,
            C.OBS_DEPTH,
            _check_array(source, C.OBS_DEPTH, self.obs_depth, np.float32, (n, h, w)),
        )
        _check_finite(
            source, C.OBS_POSE, _check_array(source, C.OBS_POSE, self.obs_pose, np.float64, (n, 4))
        )
        _check_finite(
            source,
            C.OBS_LABEL,
            _check_array(source, C.OBS_LABEL, self.obs_label, np.float64, (n, 4)),
        )
        twist = _check_array(source, C.TRAJ_TWIST, self.traj_twist, np.float64, (None, 6))
        if twist.shape[0] < 1:
            raise ShapeError(source, C.TRAJ_TWIST, "shape (T, 6) with T >= 1", twist.shape)
        _check_finite(source, C.TRAJ_TWIST, twist)
        grip = _check_array(
            source, C.TRAJ_GRIPPER, self.traj_gripper, np.float64, (twist.shape[0],)
        )
        _check_finite(source, C.TRAJ_GRIPPER, grip)
        if grip.size and (grip.min() < 0.0 or grip.max() > 1.0):
            raise InvalidValueError(
                source, C.TRAJ_GRIPPER, "values in [0, 1]", f"range [{grip.min()}, {grip.max()}]"
            )
        if self.has_frames:
            t = twist.shape[0]
            if not observations:
                raise ShapeError(
                    source, C.TRAJ_RGB, "no frames (loaded without observations)", "frames"
                )
            _check_array(source, C.TRAJ_RGB, self.traj_rgb, np.uint8, (t, h, w, 3))
            _check_finite(
                source,
                C.TRAJ_DEPTH,
                _check_array(source, C.TRAJ_DEPTH, self.traj_depth, np.float32, (t, h, w)),
            )
        if self.has_approach:
            self._validate_approach(source, observations, h, w)
        dt = self.dt
        if not isinstance(dt, (float, int, np.floating)) or not np.isfinite(dt) or dt <= 0:
            raise InvalidValueError(
                source, f"{C.TRAJ}@{C.ATTR_TRAJ_DT}", "a finite dt > 0 seconds", repr(dt)
            )
        if not isinstance(self.attributes, dict):
            raise InvalidValueError(
                source, C.ATTR_ATTRIBUTES_JSON, "a dict", type(self.attributes).__name__
            )
        try:
            json.dumps(self.attributes)
        except (TypeError, ValueError) as exc:
            raise InvalidValueError(
                source, C.ATTR_ATTRIBUTES_JSON, "JSON-serialisable attributes", exc
            ) from exc
        return self

    def _validate_approach(self, source: str, observations: bool, h: int, w: int) -> None:
        if self.approach_twist is None:
            raise ShapeError(source, C.APPROACH_TWIST, "an array beside the approach's", "None")
        twist = _check_array(source, C.APPROACH_TWIST, self.approach_twist, np.float64, (None, 6))
        a = twist.shape[0]
        if a < 1:
            raise ShapeError(source, C.APPROACH_TWIST, "shape (A, 6) with A >= 1", twist.shape)
        _check_finite(source, C.APPROACH_TWIST, twist)
        if self.approach_gripper is None:
            raise ShapeError(source, C.APPROACH_GRIPPER, f"shape ({a},)", "None")
        grip = _check_array(source, C.APPROACH_GRIPPER, self.approach_gripper, np.float64, (a,))
        _check_finite(source, C.APPROACH_GRIPPER, grip)
        if grip.min() < 0.0 or grip.max() > 1.0:
            raise InvalidValueError(
                source,
                C.APPROACH_GRIPPER,
                "values in [0, 1]",
                f"range [{grip.min()}, {grip.max()}]",
            )
        has_images = self.approach_rgb is not None or self.approach_depth is not None
        if not observations:
            if has_images:
                raise ShapeError(
                    source,
                    C.APPROACH_RGB,
                    "no approach frames (loaded without observations)",
                    "frames",
                )
            return
        if not self.has_frames:
            # the approach is frame data: it comes with the trajectory's frames
            raise ShapeError(
                source,
                C.TRAJ_RGB,
                f"the trajectory's frames beside {C.APPROACH}",
                "an approach without them",
            )
        if self.approach_rgb is None:
            raise ShapeError(source, C.APPROACH_RGB, f"shape ({a}, {h}, {w}, 3)", "None")
        if self.approach_depth is None:
            raise ShapeError(source, C.APPROACH_DEPTH, f"shape ({a}, {h}, {w})", "None")
        _check_array(source, C.APPROACH_RGB, self.approach_rgb, np.uint8, (a, h, w, 3))
        _check_finite(
            source,
            C.APPROACH_DEPTH,
            _check_array(source, C.APPROACH_DEPTH, self.approach_depth, np.float32, (a, h, w)),
        )
