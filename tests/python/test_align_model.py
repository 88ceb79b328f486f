"""Alignment network: TorchScript parity, in-graph input checks, backbones and their weights."""

import warnings

import numpy as np
import pytest
import torch

from align_helpers import SIZE, tiny
from rarbot.align.backbones import build_backbone
from rarbot.align.config import AlignConfig
from rarbot.align.export import example_inputs, script_network
from rarbot.align.model import build_network
from rarbot.weights.efficientnet_lite0 import map_lukemelas_to_timm

ERR = (RuntimeError, torch.jit.Error)  # TorchScript raises torch.jit.Error


@pytest.mark.parametrize("backbone", ["compact-cnn", "resnet18-frozen"])
def test_torchscript_matches_eager(backbone):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        net, info = build_network(tiny(backbone))
    net.label_mean.copy_(torch.tensor([0.01, 0.02, -0.01, 0.1]))
    net.label_std.copy_(torch.tensor([0.02, 0.02, 0.03, 0.2]))
    net.eval()
    ts = script_network(net)
    x = example_inputs(SIZE, batch=3)
    with torch.no_grad():
        a, b = net(*x), ts(*x)
    assert a.shape == (3, 4) and a.dtype == torch.float32
    assert float((a - b).abs().max()) <= 1e-5
    assert info["weights_random"] == (backbone != "compact-cnn")


def test_scripted_forward_checks_its_inputs():
    net, _ = build_network(tiny("compact-cnn"))
    ts = script_network(net.eval())
    rl, dl, rg, dg = example_inputs(SIZE, batch=1)
    with pytest.raises(ERR, match="expected dtype uint8"):
        ts(rl.float(), dl, rg, dg)
    with pytest.raises(ERR, match="expected dtype float32"):
        ts(rl, dl.double(), rg, dg)
    with pytest.raises(ERR, match=r"expected shape \[B,32,32,3\]"):
        ts(rl[:, :16], dl, rg, dg)
    bad = dg.clone()
    bad[0, 0, 0] = float("nan")
    with pytest.raises(ERR, match="NaN or Inf"):
        ts(rl, dl, rg, bad)


def test_frozen_backbone_without_weights_warns_loudly():
    with pytest.warns(UserWarning, match="RANDOM"):
        bb = build_backbone("resnet18-frozen", None, seed=0)
    assert bb.weights_random and bb.weights_hash == "random-seed0"


def test_torchvision_format_weights_are_loaded(tmp_path):
    import torchvision

    torch.manual_seed(123)
    ref = torchvision.models.resnet18(weights=None)
    path = tmp_path / "resnet18-test.pth"
    torch.save(ref.state_dict(), path)
    bb = build_backbone("resnet18-frozen", str(path), seed=0)
    assert not bb.weights_random and bb.weights_path == str(path)
    torch.testing.assert_close(bb.trunk[0].weight, ref.conv1.weight)
    torch.save({"not": torch.zeros(1)}, tmp_path / "bad.pth")
    with pytest.raises(ValueError, match="not a torchvision resnet18 state dict"):
        build_backbone("resnet18-frozen", str(tmp_path / "bad.pth"), seed=0)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        build_backbone("resnet18-frozen", str(tmp_path / "missing.pth"), seed=0)


def test_efficientnet_lite0_wheel_weights_are_real_imagenet_weights():
    """The PyPI wheel's weights, mapped onto timm, classify Grace Hopper as 'military uniform'
    (ImageNet class 652), the classic check for an ImageNet classifier."""
    import matplotlib.cbook as cbook
    from PIL import Image

    bb = build_backbone("efficientnet-lite0-frozen", None, seed=0)
    assert not bb.weights_random
    img = Image.open(cbook.get_sample_data("grace_hopper.jpg")).convert("RGB").resize((224, 224))
    x = torch.tensor(np.asarray(img)).permute(2, 0, 1).float()[None] / 255
    x = (x - torch.tensor(bb.mean).view(1, 3, 1, 1)) / torch.tensor(bb.std).view(1, 3, 1, 1)
    with torch.no_grad():
        top = bb.trunk.model.eval()(x).argmax(1).item()
    assert top == 652


def test_lukemelas_mapping_checks_shapes():
    src = {"a": torch.zeros(2, 3), "b": torch.zeros(4)}
    with pytest.raises(ValueError, match="expected"):
        map_lukemelas_to_timm(src, {"x": torch.zeros(2, 3), "y": torch.zeros(5)}, "f.pth")
    out = map_lukemelas_to_timm(src, {"x": torch.zeros(2, 3), "y": torch.zeros(4)}, "f.pth")
    assert list(out) == ["x", "y"]


def test_config_rejects_unknown_keys_and_backbones(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("model: {backbone: vgg}\n")
    with pytest.raises(ValueError, match="c.yaml.*model.backbone"):
        AlignConfig.load(p)
    p.write_text("train: {epochz: 3}\n")
    with pytest.raises(ValueError, match="unknown keys"):
        AlignConfig.load(p)
    p.write_text("train: {precision: fp16}\n")
    with pytest.raises(ValueError, match='c.yaml.*train.precision: expected "fp32" or "bf16"'):
        AlignConfig.load(p)


def test_head_input_scaling_is_per_group_not_per_dimension():
    """A dimension that hardly varies in training must not be amplified (one goal per demo)."""
    from rarbot.align.train import input_stats

    g = torch.Generator().manual_seed(0)
    live = torch.cat(
        [
            torch.rand(50, 6, generator=g),
            torch.full((50, 1), 2.0),
            0.5 + 0.01 * torch.rand(50, 4, generator=g),
        ],
        1,
    )
    mean, std = input_stats(live, n_rgb=7)
    assert torch.allclose(std[:7], std[0].expand(7)) and torch.allclose(std[7:], std[7].expand(4))
    assert std[0] > 0.1 and std[7] < 0.05  # depth has its own scale, features theirs
    torch.testing.assert_close(mean, live.mean(0))


def test_coarse_fine_compact_cnn_scripts_and_switches_to_the_fine_head():
    cfg = tiny("compact-cnn", input_size=16, fine_radius_m=0.05, fine_switch_m=0.03)
    net, _ = build_network(cfg)
    net.label_std.copy_(torch.tensor([0.1, 0.1, 0.1, 1.0]))
    net.fine_std.copy_(torch.tensor([0.025, 0.025, 0.025, 1.0]))
    net.eval()
    ts = script_network(net)
    x = example_inputs(SIZE, batch=3)
    with torch.no_grad():
        a, b = net(*x), ts(*x)
        assert a.shape == (3, 4) and float((a - b).abs().max()) <= 1e-5
        # raw outputs: coarse says 1 cm (row 0) or 30 cm (row 1); fine says 2 mm
        y = torch.tensor([[0.1, 0, 0, 0, 1, 0.08, 0, 0, 0, 1], [3.0, 0, 0, 0, 1, 0.08, 0, 0, 0, 1]])
        d = ts.decode_outputs(y)
    assert abs(float(d[0, 0]) - 0.002) < 1e-6  # near: the fine head
    assert abs(float(d[1, 0]) - 0.3) < 1e-6  # far: the coarse head


def test_patch_stem_embeds_full_resolution_patches_and_scripts():
    """model.patch_stem k: the first block is a k x k stride-k conv on the full input, so the
    blocks after it see the grid of an input k / 2 times smaller; every pixel counts."""
    net, _ = build_network(tiny("compact-cnn", patch_stem=4))
    stem = net.conv[0]
    assert stem.kernel_size == (4, 4) and stem.stride == (4, 4)
    net.eval()
    ts = script_network(net)
    x = example_inputs(SIZE, batch=2)
    with torch.no_grad():
        a, b = net(*x), ts(*x)
        f = net.conv(net.stack(*x))
    assert a.shape == (2, 4) and float((a - b).abs().max()) <= 1e-5
    assert f.shape[-2:] == (SIZE // 8, SIZE // 8)  # 32 -> 8 (stem) -> 4 (one 3x3 stride-2 block)
    with pytest.raises(ValueError, match="model.patch_stem: expected 0 or a k >= 2 that divides"):
        tiny("compact-cnn", patch_stem=3).validate()
    with pytest.raises(ValueError, match="model.patch_stem: only the compact-cnn"):
        tiny("resnet18-frozen", patch_stem=4).validate()


def test_pooled_input_matches_full_resolution_preprocessing():
    """Training on pre-pooled images (dataset.pooled_demo) is the exported module's computation."""
    from rarbot.align.dataset import from_demonstration, pooled_demo
    from rarbot.testing.align_scenes import alignment_demonstration

    net, _ = build_network(tiny("compact-cnn", input_size=16))
    net.eval()
    demo = from_demonstration("d", alignment_demonstration(0, 4, SIZE), SIZE)
    small = pooled_demo(demo, 16)
    with torch.no_grad():
        full = net.forward_normalised(
            torch.from_numpy(demo.obs_rgb),
            torch.from_numpy(demo.obs_depth),
            torch.from_numpy(demo.obs_rgb),
            torch.from_numpy(demo.obs_depth),
        )
        pooled = net.forward_normalised(
            torch.from_numpy(small.obs_rgb),
            torch.from_numpy(small.obs_depth),
            torch.from_numpy(small.obs_rgb),
            torch.from_numpy(small.obs_depth),
        )
    assert small.obs_rgb.shape == (4, 16, 16, 3)
    assert float((full - pooled).abs().max()) <= 1e-4


def test_masked_table_hides_the_table_from_frozen_features():
    """mask_table: the frozen encoder sees only what stands above the table plane, in eager and
    TorchScript alike (the table's texture is world-fixed in the training data)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        net, _ = build_network(tiny("resnet18-frozen", mask_table=True))
    net.eval()
    g = torch.Generator().manual_seed(0)
    rgb = torch.randint(0, 256, (2, SIZE, SIZE, 3), dtype=torch.uint8, generator=g)
    depth = torch.full((2, SIZE, SIZE), 0.30)
    depth[:, 10:18, 10:18] = 0.22  # the object
    depth[:, :, -3:] = 1.0  # the floor beyond the table's edge
    other = torch.randint(0, 256, rgb.shape, dtype=torch.uint8, generator=g)
    new_table = torch.where((depth < 0.29).unsqueeze(-1), rgb, other)  # same object, new table
    new_object = torch.where((depth < 0.29).unsqueeze(-1), other, rgb)
    with torch.no_grad():
        f = net.encoder(rgb, depth)
        assert torch.allclose(net.encoder(new_table, depth), f)
        assert not torch.allclose(net.encoder(new_object, depth), f)
        a = net(rgb, depth, new_table, depth)
        b = script_network(net)(rgb, depth, new_table, depth)
    assert float((a - b).abs().max()) <= 1e-5
    with pytest.raises(ValueError, match="table_quantile"):
        tiny("resnet18-frozen", mask_table=True, table_quantile=0.0)
