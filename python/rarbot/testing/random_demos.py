"""Random but valid demonstrations, for tests and benchmarks (no simulator needed)."""

from __future__ import annotations

import numpy as np

from rarbot.buffer.demonstration import Demonstration


def random_demonstration(
    rng: np.random.Generator | int = 0,
    height: int = 16,
    width: int = 16,
    num_observations: int = 4,
    num_steps: int = 6,
    object_id: str = "mug_000",
    object_class: str = "mug",
    task: str = "grasp",
    split: str = "train",
    frames: bool = False,
) -> Demonstration:
    """frames=True adds the trajectory's frames (drawn after everything else, so the other
    fields are the same as without them)."""
    rng = np.random.default_rng(rng)
    h, w, n, t = height, width, num_observations, num_steps
    demo = Demonstration(
        object_id=object_id,
        object_class=object_class,
        task=task,
        split=split,
        bottleneck_pose=rng.normal(size=4),
        bottleneck_rgb=rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
        bottleneck_depth=rng.uniform(0.1, 1.0, (h, w)).astype(np.float32),
        obs_rgb=rng.integers(0, 256, (n, h, w, 3), dtype=np.uint8),
        obs_depth=rng.uniform(0.1, 1.0, (n, h, w)).astype(np.float32),
        obs_pose=rng.normal(size=(n, 4)),
        obs_label=rng.normal(size=(n, 4)),
        traj_twist=rng.normal(size=(t, 6)),
        traj_gripper=rng.uniform(0.0, 1.0, t),
        dt=0.05,
        attributes={"seed": int(rng.integers(1 << 30)), "note": "synthetic"},
    )
    if frames:
        demo.traj_rgb = rng.integers(0, 256, (t, h, w, 3), dtype=np.uint8)
        demo.traj_depth = rng.uniform(0.1, 1.0, (t, h, w)).astype(np.float32)
    return demo


def assert_demos_equal(a: Demonstration, b: Demonstration, observations: bool = True) -> None:
    """Byte-equal arrays and equal metadata (raises AssertionError naming the field)."""
    for f in ("object_id", "object_class", "task", "split", "dt", "attributes"):
        assert getattr(a, f) == getattr(b, f), f
    arrays = ["bottleneck_pose", "bottleneck_rgb", "bottleneck_depth", "traj_twist", "traj_gripper"]
    if observations:
        arrays += ["obs_rgb", "obs_depth", "obs_pose", "obs_label"]
        assert a.has_frames == b.has_frames, "has_frames"
        if a.has_frames:
            arrays += ["traj_rgb", "traj_depth"]
    assert a.has_approach == b.has_approach, "has_approach"
    if a.has_approach:
        arrays += ["approach_twist", "approach_gripper"]
        if observations:
            arrays += ["approach_rgb", "approach_depth"]
    for f in arrays:
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f
