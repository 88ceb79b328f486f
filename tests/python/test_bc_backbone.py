"""BC with the paper's backbone (a frozen ResNet on RGB, the depth concatenated and scaled to
the features' range), the first N demonstrations per object, and the frames' segment."""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest
import torch

from rarbot.baselines import bc
from rarbot.baselines.bc import BCConfig, export_bc, load_frame_data, train_bc
from rarbot.buffer import MemoryBuffer, ShapeError
from rarbot.testing.random_demos import random_demonstration

SIZE = 32
RESNET = dict(
    image_size=SIZE,
    backbone="resnet18-frozen",
    feature_pool=1,
    depth_size=4,
    hidden=32,
    batch_size=16,
    lr=3e-3,
    num_threads=1,
    val_fraction=0.0,
)


def _buffer(path, objects=("mug_000", "mug_001")):
    """One demonstration per entry of `objects`; bright frames go up (gripper open), dark
    frames go down (gripper closed)."""
    b = MemoryBuffer.create(path)
    for i, obj in enumerate(objects):
        d = random_demonstration(
            i, height=SIZE, width=SIZE, num_steps=12, frames=True, object_id=obj
        )
        d.traj_twist[:] = 0.0
        d.traj_twist[:, 2] = np.where(np.arange(12) < 6, 0.05, -0.05)
        d.traj_gripper[:] = (np.arange(12) >= 6).astype(np.float64)
        d.traj_rgb[:6] = np.clip(d.traj_rgb[:6].astype(int) // 4 + 190, 0, 255)
        d.traj_rgb[6:] //= 4
        b.append(d)
    return b


def test_bc_on_a_frozen_resnet_trains_only_its_head_and_exports(tmp_path):
    buffer = _buffer(tmp_path / "buf")
    cfg = BCConfig(steps=120, **RESNET)
    with pytest.warns(UserWarning, match="RANDOM"):  # no resnet18 weights on disk
        net, info = train_bc(buffer, cfg, tmp_path / "bc", progress=False)
    trunk = bc.build_policy_net(cfg, bc.frame_stats(load_frame_data(buffer)))[0].encoder
    # frozen: the backbone is the seeded random init it started from, BatchNorm stats included
    for (k, a), b in zip(
        net.encoder.state_dict().items(), trunk.state_dict().values(), strict=True
    ):
        assert torch.equal(a, b), k
    # depth scaled to the features' range: after standardisation both groups have unit spread
    data = load_frame_data(buffer)
    with torch.no_grad():
        f = net.encoder(torch.from_numpy(data.rgb), torch.from_numpy(data.depth))
        z = (f - net.in_mean) / net.in_std
    n_rgb = net.encoder.dim - cfg.depth_size**2
    assert net.in_std[n_rgb:].unique().numel() == 1 and net.in_std[:n_rgb].unique().numel() == 1
    assert 0.9 < float(z[:, :n_rgb].std()) < 1.1 and 0.9 < float(z[:, n_rgb:].std()) < 1.1
    rows = (tmp_path / "bc" / "curve.csv").read_text().splitlines()
    first, last = float(rows[1].split(",")[1]), float(rows[-1].split(",")[1])
    assert last < 0.5 * first, (first, last)

    manifest = json.loads(export_bc(net, cfg, info, tmp_path / "bc").read_text())
    assert manifest["backbone"] == "resnet18-frozen" and manifest["weights_random"] is True
    assert manifest["weights_hash"] == "random-seed0"
    ts = torch.jit.load(str(tmp_path / "bc" / "model.ts"))
    rgb, depth = torch.from_numpy(data.rgb[[0, 11]]), torch.from_numpy(data.depth[[0, 11]])
    with torch.no_grad():
        eager = net(rgb, depth)
    scripted = ts(rgb, depth)
    assert all(torch.allclose(a, b, atol=1e-5) for a, b in zip(eager, scripted, strict=True))
    assert scripted[0][0, 2] > 0.02 and scripted[0][1, 2] < -0.02, scripted
    assert scripted[1][0, 0] < 0.5 < scripted[1][1, 0], scripted


def test_demos_per_object_takes_the_first_of_each_object_in_buffer_order(tmp_path):
    buffer = _buffer(tmp_path / "buf", ("mug_000", "mug_001", "mug_000", "mug_000"))
    assert load_frame_data(buffer).names == ["demo_00000", "demo_00001"]
    assert load_frame_data(buffer, demos_per_object=2).names == [
        "demo_00000",
        "demo_00001",
        "demo_00002",
    ]
    assert len(load_frame_data(buffer, demos_per_object=0).names) == 4
    with pytest.raises(ValueError, match="demos_per_object: expected >= 0"):
        load_frame_data(buffer, demos_per_object=-1)


def test_train_bc_cli_takes_demos_per_object_and_a_frozen_backbone(tmp_path, capsys):
    from rarbot.cli import main

    _buffer(tmp_path / "buf", ("mug_000", "mug_000", "mug_001"))
    (tmp_path / "c.yaml").write_text(
        "\n".join(f"{k}: {json.dumps(v)}" for k, v in {**RESNET, "steps": 5}.items()) + "\n"
    )
    argv = ["train-bc", "--buffer", str(tmp_path / "buf"), "--config", str(tmp_path / "c.yaml")]
    with pytest.warns(UserWarning, match="RANDOM"):
        assert main([*argv, "--out", str(tmp_path / "m"), "--demos-per-object", "2"]) == 0
    man = json.loads((tmp_path / "m" / "manifest.json").read_text())
    assert man["demos_per_object"] == 2 and len(man["training"]["demos"]) == 3
    assert man["segment"] == "trajectory"
    assert "frames: segment 'trajectory' (auto: 3 of 3 demonstrations have no approach" in (
        capsys.readouterr().out
    )


def test_segment_all_needs_the_approach_frames(tmp_path, monkeypatch):
    buffer = _buffer(tmp_path / "buf")
    with pytest.raises(ShapeError, match=r"demo_00000.h5: approach/rgb: expected the approach"):
        load_frame_data(buffer, segment="all")
    # a buffer whose files hold the approach group and whose reader takes `segment` (helper
    # "data"): "auto" trains on approach + trajectory and says so
    read = MemoryBuffer.load_frames
    asked = []

    def load_frames(self, name, segment="all"):
        asked.append(segment)
        f = read(self, name)
        if segment == "all":  # stand-in approach: the trajectory's frames twice
            for key in ("rgb", "depth", "twist", "gripper"):
                setattr(f, key, np.concatenate([getattr(f, key)] * 2))
        return f

    monkeypatch.setattr(MemoryBuffer, "load_frames", load_frames)
    monkeypatch.setattr(bc, "has_approach", lambda path: True)
    assert "segment" in inspect.signature(buffer.load_frames).parameters
    data = load_frame_data(buffer, segment="auto")
    assert data.segment == "all" and asked == ["all", "all"] and len(data.twist) == 48
    assert load_frame_data(buffer, segment="trajectory").segment == "trajectory"
    assert asked[-1] == "trajectory"


def test_bc_config_refuses_an_unknown_backbone_and_reads_the_resnet_config():
    with pytest.raises(ValueError, match="backbone: expected one of"):
        BCConfig(backbone="vit").validate()
    cfg = BCConfig.from_yaml("training/configs/bc_resnet18.yaml")
    assert cfg.backbone == "resnet18-frozen" and cfg.segment == "auto"
