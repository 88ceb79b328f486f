"""A learnable toy alignment scene (no simulator): a textured blob and an oriented bar drawn
where the displacement d^E would put the object, so that (o_i, o_b) -> d^E_i is a real mapping.
For tests and benchmarks; real data comes from `rarbot collect`. (Not the retrieval scenes of
rarbot.testing.retrieval_scenes, whose labels are random and whose views vary by object class.)"""

from __future__ import annotations

import numpy as np


def render(d: np.ndarray, size: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Image of an object seen from a pose displaced by d = (x, y, z, theta) from the bottleneck."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    c = size / 2
    scale = size / 0.2  # 20 cm across the image
    cx, cy = c - d[1] * scale, c - d[0] * scale
    radius = size * 0.15 * (0.35 / (0.35 + d[2]))
    blob = ((xx - cx) ** 2 + (yy - cy) ** 2) < radius**2
    ang = -d[3]
    u = (xx - cx) * np.cos(ang) + (yy - cy) * np.sin(ang)
    v = -(xx - cx) * np.sin(ang) + (yy - cy) * np.cos(ang)
    bar = (np.abs(v) < size * 0.03) & (np.abs(u) < radius * 1.8)
    rgb = np.full((size, size, 3), 90, np.float32) + rng.normal(0, 3, (size, size, 3))
    rgb[blob] = (200, 60, 40)
    rgb[bar] = (30, 160, 220)
    depth = np.full((size, size), 0.35 + d[2], np.float32)
    depth[blob | bar] -= 0.05
    return np.clip(rgb, 0, 255).astype(np.uint8), depth.astype(np.float32)


def alignment_demonstration(
    index: int,
    num_observations: int = 32,
    size: int = 32,
    split: str = "train",
    object_id: str | None = None,
    object_class: str = "mug",
    seed: int = 0,
):
    """A valid rarbot.buffer.Demonstration of one toy object whose observations are rendered
    from their labels d^E (so an aligner can learn them); the trajectory is a stub."""
    from rarbot.buffer import Demonstration

    rng = np.random.default_rng(seed * 1000 + index)
    labels = np.column_stack(
        [
            rng.uniform(-0.04, 0.04, num_observations),
            rng.uniform(-0.04, 0.04, num_observations),
            rng.uniform(-0.05, 0.05, num_observations),
            rng.uniform(-0.5, 0.5, num_observations),
        ]
    )
    obs = [render(labels[i], size, seed * 7919 + index * 131 + i) for i in range(num_observations)]
    goal = render(np.zeros(4), size, seed * 7919 + index * 131 + 10_000)
    b = np.array([0.5, 0.0, 0.1, 0.0])
    return Demonstration(
        object_id=object_id or f"{object_class}_{index:03d}",
        object_class=object_class,
        task="grasp",
        split=split,
        bottleneck_pose=b,
        bottleneck_rgb=goal[0],
        bottleneck_depth=goal[1],
        obs_rgb=np.stack([o[0] for o in obs]),
        obs_depth=np.stack([o[1] for o in obs]),
        obs_pose=b[None] - labels,
        obs_label=labels,
        traj_twist=np.zeros((3, 6)),
        traj_gripper=np.zeros(3),
        dt=0.05,
        attributes={"synthetic": True},
    )


def write_alignment_buffer(
    path,
    num_train: int = 3,
    num_intra: int = 1,
    num_observations: int = 32,
    size: int = 32,
    seed: int = 0,
):
    """A buffer of `num_train` train and `num_intra` intra demonstrations of the toy scene."""
    from rarbot.buffer import MemoryBuffer

    buf = MemoryBuffer.create(path)
    for i in range(num_train + num_intra):
        split = "train" if i < num_train else "intra"
        buf.append(alignment_demonstration(i, num_observations, size, split, seed=seed))
    return buf
