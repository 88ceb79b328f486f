"""BC-GUAPO (rarbot train-guapo): the aligner without a goal (paper Sec. IV-A) ignores the goal
inputs of the export contract, refuses the goal-only training options, records
goal_conditioned false; train-guapo exports it and a last-inch BC policy ("bc-guapo") trained on
the first demonstration of each object."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch

from rarbot import constants as C
from rarbot.align.checkpoint import load_checkpoint
from rarbot.align.config import AlignConfig
from rarbot.align.export import example_inputs, load_exported, script_network
from rarbot.align.model import build_network
from rarbot.buffer import MemoryBuffer
from rarbot.testing.align_scenes import alignment_demonstration

SIZE = 32


def _cfg(backbone: str, goal_conditioned: bool, **extra) -> AlignConfig:
    return AlignConfig.from_dict(
        {
            "image_size": SIZE,
            "model": {
                "backbone": backbone,
                "hidden": [16],
                "compact_channels": [8, 8],
                "feature_pool": 1,
                "depth_size": 4,
                "goal_conditioned": goal_conditioned,
            },
            **extra,
        }
    )


@pytest.mark.parametrize("backbone", ["compact-cnn", "resnet18-frozen"])
def test_the_non_goal_aligner_ignores_the_goal_inputs(backbone):
    with pytest.warns(UserWarning, match="RANDOM") if backbone != "compact-cnn" else _nothing():
        net, info = build_network(_cfg(backbone, False))
    assert info["goal_conditioned"] is False
    net.eval()
    rl, dl, rg, dg = example_inputs(SIZE, batch=3, seed=1)
    _, _, rg2, dg2 = example_inputs(SIZE, batch=3, seed=2)
    with torch.no_grad():
        a = net(rl, dl, rg, dg)
        assert torch.equal(a, net(rl, dl, rg2, dg2))
        # the live images do matter
        assert not torch.allclose(a, net(rg, dg, rg, dg))
        # any placeholder goal (the runtime has none): not even checked
        empty = torch.zeros((0, 0, 0, 3), dtype=torch.uint8), torch.zeros((0, 0, 0))
        assert torch.equal(a, net(rl, dl, *empty))
        if backbone == "compact-cnn":  # (a ResNet's first TorchScript runs cost ~5 s)
            ts = script_network(net)
            assert torch.allclose(ts(rl, dl, *empty), a, atol=1e-6)
            assert torch.allclose(ts(rl, dl, rg2, dg2), a, atol=1e-6)
            # the goal-conditioned twin reads the goal (a control for the assertions above)
            conditioned = build_network(_cfg(backbone, True))[0].eval()
            assert not torch.allclose(conditioned(rl, dl, rg, dg), conditioned(rl, dl, rg2, dg2))


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize(
    "extra, field",
    [
        ({"data": {"goal_swap_fraction": 0.3}}, "data.goal_swap_fraction"),
        ({"augment": {"reverse_pairs": 0.5}}, "augment.reverse_pairs"),
    ],
)
def test_goal_only_options_are_refused_without_a_goal(extra, field):
    with pytest.raises(ValueError, match=rf"{field}: expected .*goal_conditioned false"):
        _cfg("compact-cnn", False, **extra)
    _cfg("compact-cnn", True, **extra)  # fine with a goal
    with pytest.raises(ValueError, match="model.reverse_average: expected false"):
        AlignConfig.from_dict(
            {"model": {"goal_conditioned": False, "reverse_average": True}, "image_size": SIZE}
        )
    with pytest.raises(ValueError, match="model.goal_conditioned: expected true or false"):
        AlignConfig.from_dict({"model": {"goal_conditioned": "no"}})


def _buffer(path, frames: bool = True) -> MemoryBuffer:
    """Three objects (mug_000 twice, then mug_001, mug_002) with learnable alignment
    observations and, with `frames`, trajectory frames whose action the image tells apart."""
    buf = MemoryBuffer.create(path)
    for k, index in enumerate([0, 0, 1, 2]):
        d = alignment_demonstration(index, num_observations=24, size=SIZE, seed=k)
        t = 10
        d.traj_twist = np.zeros((t, 6))
        d.traj_twist[:, 2] = np.where(np.arange(t) < 5, 0.05, -0.05)
        d.traj_gripper = (np.arange(t) >= 5).astype(np.float64)
        if frames:  # textured (GroupNorm erases a uniform image's level)
            rng = np.random.default_rng(k)
            level = np.where(np.arange(t) < 5, 200, 40)[:, None, None, None]
            noise = rng.integers(-30, 30, (t, SIZE, SIZE, 3))
            d.traj_rgb = (level + noise).astype(np.uint8)
            d.traj_depth = rng.uniform(0.2, 0.4, (t, SIZE, SIZE)).astype(np.float32)
        buf.append(d)
    return buf


GUAPO_YAML = f"""name: tiny_guapo
align:
  image_size: {SIZE}
  model: {{backbone: compact-cnn, compact_channels: [8, 16], hidden: [32], dropout: 0.0,
    input_size: 16}}
  data: {{heldout_pose_fraction: 0.2}}
  train: {{epochs: 20, batch_size: 16, lr: 0.003, patience: 100, num_threads: 1}}
policy:
  image_size: {SIZE}
  input_size: 16
  channels: [8, 8]
  hidden: 16
  steps: 100
  batch_size: 16
  lr: 0.003
  val_fraction: 0.0
  num_threads: 1
"""


def test_train_guapo_exports_a_non_goal_aligner_and_a_last_inch_policy(tmp_path):
    from rarbot.cli import main

    _buffer(tmp_path / "buf")
    (tmp_path / "g.yaml").write_text(GUAPO_YAML)
    out = tmp_path / "models" / "guapo"
    argv = ["train-guapo", "--buffer", str(tmp_path / "buf"), "--config", str(tmp_path / "g.yaml")]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0

    summary = json.loads((out / "guapo.json").read_text())
    # --demos-per-object 1 (default): the first demo of mug_000, not its second
    assert summary["align"]["demos"] == ["demo_00000", "demo_00002", "demo_00003"]
    assert summary["policy"]["demos"] == ["demo_00000", "demo_00002", "demo_00003"]
    assert summary["policy"]["segment"] == "trajectory"

    align = json.loads((out / "align" / C.MODEL_MANIFEST_NAME).read_text())
    assert align["kind"] == "alignment" and align["goal_conditioned"] is False
    assert align["config"]["model"]["goal_conditioned"] is False
    assert len(align["inputs"]) == 4  # the export contract is kept
    ts, _ = load_exported(out / "align", goal_conditioned=False)
    with pytest.raises(ValueError, match=r"manifest.json: field 'goal_conditioned': expected true"):
        load_exported(out / "align", goal_conditioned=True)
    # TorchScript = the checkpoint's eager network; the goal does not matter
    net, _, _ = load_checkpoint(out / "align")
    rl, dl, rg, dg = example_inputs(SIZE, seed=3)
    with torch.no_grad():
        assert torch.allclose(ts(rl, dl, rg, dg), net(rl, dl, rg, dg), atol=1e-5)
        assert torch.equal(ts(rl, dl, rg, dg), ts(rl, dl, dg.new_zeros(0).byte(), dg[:0]))
    # it learned the displacement from the live image alone
    hist = json.loads((out / "align" / "metrics.json").read_text())["history"]
    assert hist[-1]["train_loss"] < 0.5 * hist[0]["train_loss"], hist
    assert (out / "align" / "learning_curve.png").stat().st_size > 1000

    policy = json.loads((out / "policy" / C.MODEL_MANIFEST_NAME).read_text())
    assert policy["kind"] == "policy" and policy["policy"] == {"method": "bc-guapo", "dt": 0.05}
    assert policy["segment"] == "trajectory" and policy["demos_per_object"] == 1
    rows = list(csv.DictReader((out / "policy" / "curve.csv").open()))
    assert float(rows[-1]["train_loss"]) < 0.5 * float(rows[0]["train_loss"]), rows
    assert (out / "policy" / "learning_curve.png").stat().st_size > 1000
    pts = torch.jit.load(str(out / "policy" / C.MODEL_ARTIFACT_NAME))
    frames = MemoryBuffer.open(tmp_path / "buf").load_frames("demo_00002")
    twist, gripper = pts(
        torch.from_numpy(frames.rgb[[0, 9]]), torch.from_numpy(frames.depth[[0, 9]])
    )
    assert twist[0, 2] > 0.02 and twist[1, 2] < -0.02 and gripper[0, 0] < 0.5 < gripper[1, 0]


def test_train_guapo_refuses_a_memory_without_frames_before_training(tmp_path, capsys):
    from rarbot.cli import main

    _buffer(tmp_path / "old", frames=False)
    (tmp_path / "g.yaml").write_text(GUAPO_YAML)
    argv = ["train-guapo", "--buffer", str(tmp_path / "old"), "--config", str(tmp_path / "g.yaml")]
    assert main([*argv, "--out", str(tmp_path / "m"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "demo_00000.h5: trajectory/rgb: expected the wrist observation" in err, err
    assert not (tmp_path / "m" / "align").exists()  # refused before the aligner trained


def test_guapo_config_fields_are_checked(tmp_path):
    from rarbot.baselines.guapo import GuapoConfig

    cfg = GuapoConfig.load("training/configs/guapo_compact.yaml")
    assert cfg.align.model.goal_conditioned is False and cfg.policy.segment == "trajectory"
    bad = {
        "align:\n  model: {goal_conditioned: true}\n": "align.model.goal_conditioned: expected false",
        "policy: {segment: all}\n": "policy.segment: expected 'trajectory'",
        "align: {data: {goal_swap_fraction: 0.3}}\n": "align.data.goal_swap_fraction",
        "policy: {image_size: 64, input_size: 16}\n": "policy.image_size: expected the aligner",
        "polcy: {}\n": "unknown keys",
    }
    for k, (text, message) in enumerate(bad.items()):
        path = tmp_path / f"c{k}.yaml"
        path.write_text(text)
        with pytest.raises(ValueError, match=message):
            GuapoConfig.load(path)


def test_a_manifest_with_a_non_bool_goal_conditioned_is_refused(tmp_path):
    from rarbot.align.export import export_network

    net, info = build_network(_cfg("compact-cnn", False))
    path = export_network(net, _cfg("compact-cnn", False), info, tmp_path / "a")
    man = json.loads(path.read_text())
    assert man["goal_conditioned"] is False
    man["goal_conditioned"] = "false"
    path.write_text(json.dumps(man))
    with pytest.raises(ValueError, match=r"a/manifest.json: field 'goal_conditioned': expected"):
        load_exported(tmp_path / "a")
