"""Shared test artefacts for the runtime's end-to-end tests (rarbot-deploy, rarbot eval): the
stand-in TorchScript models of tests/cpp/runtime/make_test_models.py and a one-demonstration
buffer with those models' features, under one directory."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

from rarbot import constants as C
from rarbot.buffer import Demonstration, MemoryBuffer

ROOT = Path(__file__).resolve().parents[2]
# make_test_models.py's encoder: name and weights hash its features are stored under.
ENCODER_NAME, ENCODER_HASH = "onehot", "0123456789abcdef0123"


def make_deploy_artefacts(
    out: Path,
    size: int = 128,
    object_id: str = "mug_00",
    catalog_seed: int | None = None,
    frames: bool = False,
) -> None:
    """out/encoder, out/align and the baselines' stand-ins (align_nogoal, align_still,
    policy_bc, policy_guapo: make_test_models.py; `size` px) and out/buffer (one demo of 3
    steps; with catalog_seed, the demo records it as a collection on that catalog does; with
    frames, its trajectory frames and their features, for VINN)."""
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "tests/cpp/runtime/make_test_models.py"),
            str(out),
            str(size),
            "3",
        ],
        check=True,
        capture_output=True,
    )
    encoder = torch.jit.load(str(out / "encoder" / "model.ts"))
    buffer = MemoryBuffer.create(out / "buffer")
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (2, size, size, 3), dtype=np.uint8)
    depth = np.full((2, size, size), 0.5, np.float32)
    b = np.array([0.0, 0.0, 0.3, 0.0])
    demo = Demonstration(
        object_id=object_id,
        object_class="mug",
        task="grasp",
        split="train",
        bottleneck_pose=b,
        bottleneck_rgb=rgb[0],
        bottleneck_depth=depth[0],
        obs_rgb=rgb,
        obs_depth=depth,
        obs_pose=np.stack([b, b]),
        obs_label=np.zeros((2, 4)),
        traj_twist=np.zeros((3, 6)),
        traj_gripper=np.zeros(3),
        dt=0.05,
        attributes={} if catalog_seed is None else {C.ATTRS_CATALOG_SEED: catalog_seed},
        traj_rgb=np.concatenate([rgb, rgb[:1]]) if frames else None,
        traj_depth=np.full((3, size, size), 0.5, np.float32) if frames else None,
    )
    name = buffer.append(demo)
    with torch.no_grad():
        f = encoder(torch.from_numpy(rgb), torch.from_numpy(depth)).numpy()
    buffer.write_features(ENCODER_NAME, ENCODER_HASH, {name: (f, f[0])})
    if frames:
        buffer.write_frame_features(ENCODER_NAME, ENCODER_HASH, {name: np.concatenate([f, f[:1]])})
