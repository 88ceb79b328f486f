"""Synthetic RGB-D wrist views of simple object classes on a table, as real rarbot buffers, for
tests, the notebook's offline run and benchmarks when no simulator buffer is at hand. (Not the
alignment scene of rarbot.testing.align_scenes: here the labels are random and what varies is
the object's class and instance.)

Each class has a shape (disc, box, bar, ring), a hue and a height; each object instance jitters
them; each observation moves, rotates and scales the object in the view (the poses of the
autonomous data collection). Retrieval on these is learnable from colour + shape, so a working
encoder scores well above chance and a broken one does not."""

from __future__ import annotations

import colorsys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rarbot.buffer import Demonstration, MemoryBuffer

TABLE_DEPTH_M = 0.5


@dataclass(frozen=True)
class ObjectClass:
    name: str
    shape: str  # disc, box, bar, ring
    hue: float  # 0-1
    height_m: float
    size: float  # fraction of the image width


CLASSES = (
    # pairs of classes share a hue, so that colour alone cannot tell them apart
    ObjectClass("mug", "ring", 0.02, 0.10, 0.30),
    ObjectClass("box", "box", 0.05, 0.08, 0.34),
    ObjectClass("bottle", "disc", 0.33, 0.22, 0.18),
    ObjectClass("bowl", "disc", 0.36, 0.06, 0.40),
    ObjectClass("spatula", "bar", 0.60, 0.03, 0.45),
)


def _render(
    cls: ObjectClass,
    inst: np.random.Generator,
    view: np.random.Generator,
    size: int,
    hue_jit: float,
    size_jit: float,
    h_jit: float,
):
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    cx, cy = 0.5 + view.uniform(-0.15, 0.15, 2)
    ang = view.uniform(0, np.pi)
    scale = (cls.size * size_jit) * view.uniform(0.85, 1.15)
    u = (xx - cx) * np.cos(ang) + (yy - cy) * np.sin(ang)
    v = -(xx - cx) * np.sin(ang) + (yy - cy) * np.cos(ang)
    r = np.hypot(u, v)
    if cls.shape == "disc":
        mask = r < scale / 2
    elif cls.shape == "ring":
        mask = (r < scale / 2) & (r > scale / 4)
    elif cls.shape == "box":
        mask = (np.abs(u) < scale / 2) & (np.abs(v) < scale / 3)
    else:  # bar
        mask = (np.abs(u) < scale / 2) & (np.abs(v) < scale / 10)
    table = np.array([150, 140, 130], np.float32) + view.normal(0, 6, (size, size, 1)).astype(
        np.float32
    )
    colour = np.array(colorsys.hsv_to_rgb((cls.hue + hue_jit) % 1.0, 0.75, 0.85), np.float32) * 255
    shade = 1.0 - 0.25 * (r / max(scale, 1e-3))[..., None]
    rgb = np.where(mask[..., None], colour * shade, table)
    rgb = np.clip(rgb + view.normal(0, 4, rgb.shape), 0, 255).astype(np.uint8)
    depth = np.full((size, size), TABLE_DEPTH_M, np.float32) * view.uniform(0.95, 1.05)
    depth = np.where(mask, depth - cls.height_m * h_jit, depth).astype(np.float32)
    return rgb, depth + view.normal(0, 1e-3, depth.shape).astype(np.float32)


def object_class_demonstration(
    cls: ObjectClass,
    instance: int,
    split: str,
    size: int = 64,
    num_observations: int = 6,
    seed: int = 0,
) -> Demonstration:
    """Instance `instance` of class `cls`: the bottleneck view and `num_observations` views from
    random poses; labels and trajectory are random stubs (retrieval does not read them)."""
    inst = np.random.default_rng([seed, instance, sum(map(ord, cls.name))])
    hue_jit, size_jit, h_jit = (
        inst.uniform(-0.08, 0.08),
        inst.uniform(0.8, 1.2),
        inst.uniform(0.8, 1.2),
    )
    views = [
        _render(
            cls,
            inst,
            np.random.default_rng([seed, instance, i, sum(map(ord, cls.name))]),
            size,
            hue_jit,
            size_jit,
            h_jit,
        )
        for i in range(num_observations + 1)
    ]
    n, t = num_observations, 4
    return Demonstration(
        object_id=f"{cls.name}_{instance:03d}",
        object_class=cls.name,
        task="grasp",
        split=split,
        bottleneck_pose=np.zeros(4),
        bottleneck_rgb=views[0][0],
        bottleneck_depth=views[0][1],
        obs_rgb=np.stack([v[0] for v in views[1:]]),
        obs_depth=np.stack([v[1] for v in views[1:]]),
        obs_pose=inst.normal(size=(n, 4)),
        obs_label=inst.normal(size=(n, 4)),
        traj_twist=np.zeros((t, 6)),
        traj_gripper=np.zeros(t),
        dt=0.05,
        attributes={"synthetic": True},
    )


def make_retrieval_buffer(
    path: str | Path,
    split: str,
    instances: range,
    size: int = 64,
    num_observations: int = 6,
    classes=CLASSES,
    seed: int = 0,
) -> MemoryBuffer:
    """A buffer with one demonstration per (class, instance)."""
    buf = MemoryBuffer.create(path)
    for cls in classes:
        for i in instances:
            buf.append(object_class_demonstration(cls, i, split, size, num_observations, seed))
    return buf


def make_retrieval_pair(
    root: str | Path,
    train_instances: int = 3,
    query_instances: int = 2,
    size: int = 64,
    num_observations: int = 6,
) -> tuple[MemoryBuffer, MemoryBuffer]:
    """(memory buffer of training objects, buffer of unseen intra-class query objects)."""
    root = Path(root)
    memory = make_retrieval_buffer(
        root / "memory", "train", range(train_instances), size, num_observations
    )
    queries = make_retrieval_buffer(
        root / "queries", "intra", range(100, 100 + query_instances), size, num_observations
    )
    return memory, queries
