"""BC (rarbot train-bc): trained on the memory's demonstration frames, exported as a TorchScript
`kind: policy` with its manifest; a memory without frames is refused naming file and field."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from rarbot.baselines.bc import BCConfig, export_bc, load_frame_data, train_bc
from rarbot.buffer import MemoryBuffer, ShapeError
from rarbot.testing.random_demos import random_demonstration

TINY = dict(
    image_size=16, input_size=8, channels=[8, 8], hidden=16, batch_size=16, lr=3e-3, num_threads=1
)


def _buffer(path, frames=True):
    b = MemoryBuffer.create(path)
    for i in range(2):
        d = random_demonstration(i, num_steps=12, frames=frames, object_id=f"mug_{i:03d}")
        # Two actions the image tells apart: bright frames go up, dark frames go down.
        d.traj_twist[:] = 0.0
        d.traj_twist[:, 2] = np.where(np.arange(12) < 6, 0.05, -0.05)
        d.traj_gripper[:] = (np.arange(12) >= 6).astype(np.float64)
        if frames:
            d.traj_rgb[:6] = 230
            d.traj_rgb[6:] = 20
        b.append(d)
    return b


def test_trains_on_the_frames_and_exports_a_policy(tmp_path):
    buffer = _buffer(tmp_path / "buf")
    data = load_frame_data(buffer)
    assert data.rgb.shape == (24, 16, 16, 3) and data.twist.shape == (24, 6)
    cfg = BCConfig(steps=150, val_fraction=0.0, **TINY)
    net, info = train_bc(buffer, cfg, tmp_path / "bc", progress=False)
    rows = (tmp_path / "bc" / "curve.csv").read_text().splitlines()
    assert rows[0].startswith("step,train_loss") and len(rows) > 5
    first, last = float(rows[1].split(",")[1]), float(rows[-1].split(",")[1])
    assert last < 0.5 * first, (first, last)
    manifest = json.loads(export_bc(net, cfg, info, tmp_path / "bc").read_text())
    assert manifest["kind"] == "policy" and manifest["policy"] == {"method": "bc", "dt": 0.05}
    assert manifest["backbone"] == "compact-cnn" and manifest["weights_random"] is False
    # no approach group in these files: the trajectory, and the log / manifest say so
    assert manifest["segment"] == "trajectory" and info["segment"] == "trajectory"
    assert "no approach frames" in info["segment_reason"]
    assert (tmp_path / "bc" / "learning_curve.png").stat().st_size > 1000
    assert [o["shape"] for o in manifest["outputs"]] == [["B", 6], ["B", 1]]
    ts = torch.jit.load(str(tmp_path / "bc" / "model.ts"))
    rgb = torch.from_numpy(data.rgb[[0, 11]])
    twist, gripper = ts(rgb, torch.from_numpy(data.depth[[0, 11]]))
    assert twist.shape == (2, 6) and gripper.shape == (2, 1)
    # de-normalised inside the module: metres per second, the demonstrations' actions
    assert twist[0, 2] > 0.03 and twist[1, 2] < -0.03, twist
    assert gripper[0, 0] < 0.3 < 0.7 < gripper[1, 0], gripper


def test_a_memory_without_frames_is_refused(tmp_path):
    buffer = _buffer(tmp_path / "old", frames=False)
    with pytest.raises(ShapeError, match=r"demo_00000.h5: trajectory/rgb: expected the wrist"):
        train_bc(buffer, BCConfig(steps=1, **TINY), tmp_path / "bc", progress=False)


def test_config_fields_are_checked(tmp_path):
    (tmp_path / "c.yaml").write_text("steps: 0\n")
    with pytest.raises(ValueError, match="c.yaml: steps: expected >= 1, got 0"):
        BCConfig.from_yaml(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("lr: 0.1\nlearning_rate: 1\n")
    with pytest.raises(ValueError, match="unknown BC config fields"):
        BCConfig.from_yaml(tmp_path / "d.yaml")
    assert BCConfig.from_yaml("training/configs/bc_compact.yaml").name == "bc_compact"
