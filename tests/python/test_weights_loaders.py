"""Loaders of the official checkpoint formats, on tiny synthetic checkpoints saved in each
official key layout from randomly initialised timm / torchvision / open_clip models."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F
from timm.layers import resample_abs_pos_embed
from torch import nn

from rarbot.retrieval.encoders import clip as clip_enc
from rarbot.retrieval.encoders import dino as dino_enc
from rarbot.retrieval.encoders import resnet as resnet_enc
from rarbot.retrieval.export import example_inputs
from rarbot.retrieval.registry import build_encoder
from rarbot.weights.hashing import sha256_file
from rarbot.weights.registry import WeightsError


def _same_params(a: nn.Module, b: nn.Module, skip=()):
    sa, sb = a.state_dict(), b.state_dict()
    assert sa.keys() == sb.keys()
    for k in sa:
        if k not in skip:
            assert torch.equal(sa[k], sb[k]), k


@torch.no_grad()
def test_dino_pth_layout_loads_and_resamples_pos_embed(tmp_path):
    torch.manual_seed(1)
    src = dino_enc.build_vit("vit_small_patch16_224", 224, tiny=True)  # DINO's released 224 grid
    sd = src.state_dict()
    # facebookresearch/dino key layout: raw ViT keys, no head
    assert {
        "cls_token",
        "pos_embed",
        "patch_embed.proj.weight",
        "blocks.1.attn.qkv.weight",
        "blocks.0.mlp.fc2.bias",
        "norm.weight",
    } <= sd.keys()
    assert not any(k.startswith("head") for k in sd)
    path = tmp_path / "dino_deitsmall16_pretrain.pth"
    torch.save(sd, path)
    enc = build_encoder("dino_vits16", weights=path, tiny=True)
    vit = enc.features.backbone
    _same_params(vit, src, skip={"pos_embed"})
    want = resample_abs_pos_embed(src.pos_embed, (8, 8), num_prefix_tokens=1)  # 128 / 16
    assert torch.allclose(vit.pos_embed, want, atol=1e-6)
    assert enc.weights_hash == sha256_file(path)
    # same outputs as the source architecture given the same (resampled) weights
    ref = dino_enc.build_vit("vit_small_patch16_224", 128, tiny=True)
    ref.load_state_dict({**sd, "pos_embed": want})
    rgb, depth = example_inputs(2)
    x = enc.features.preprocess(rgb)
    assert torch.allclose(enc(rgb, depth), F.normalize(ref(x), dim=-1), atol=1e-5)


@torch.no_grad()
def test_dino_full_training_checkpoint_uses_teacher(tmp_path):
    src = dino_enc.build_vit("vit_small_patch8_224", 224, tiny=True)
    teacher = {f"backbone.{k}": v for k, v in src.state_dict().items()}
    teacher["head.mlp.0.weight"] = torch.zeros(4, 4)
    path = tmp_path / "checkpoint.pth"
    torch.save({"teacher": teacher, "student": {}}, path)
    enc = build_encoder("dino_vits8", weights=path, tiny=True)
    _same_params(enc.features.backbone, src, skip={"pos_embed"})


@torch.no_grad()
def test_dinov2_pth_layout(tmp_path):
    src = dino_enc.build_vit("vit_small_patch14_dinov2", 518, tiny=True)  # DINOv2's 37x37 grid
    sd = dict(src.state_dict())
    assert "blocks.0.ls1.gamma" in sd  # DINOv2's LayerScale naming
    sd["mask_token"] = torch.zeros(1, sd["cls_token"].shape[-1])  # present in the official file
    path = tmp_path / "dinov2_vits14_pretrain.pth"
    torch.save(sd, path)
    enc = build_encoder("dinov2_vits14", weights=path, tiny=True)
    _same_params(enc.features.backbone, src, skip={"pos_embed"})
    want = resample_abs_pos_embed(src.pos_embed, (16, 16), num_prefix_tokens=1)
    assert torch.allclose(enc.features.backbone.pos_embed, want, atol=1e-6)


def test_wrong_architecture_names_first_offending_key(tmp_path):
    vits16 = dino_enc.build_vit("vit_small_patch16_224", 224, tiny=True)
    path = tmp_path / "s16.pth"
    torch.save(vits16.state_dict(), path)
    with pytest.raises(
        WeightsError, match=r"patch_embed\.proj\.weight.*\(48, 3, 16, 16\).*\(48, 3, 8, 8\)"
    ):
        build_encoder("dino_vits8", weights=path, tiny=True)
    with pytest.raises(
        WeightsError, match=r"\(48, 3, 16, 16\), the model expects \(384, 3, 16, 16\)"
    ):
        build_encoder("dino_vits16", weights=path, tiny=False)  # tiny file, full model
    r3m = {
        "r3m": {
            f"module.convnet.{k}": v
            for k, v in __import__("torchvision").models.resnet18().state_dict().items()
        }
    }
    torch.save(r3m, tmp_path / "r18.pt")
    with pytest.raises(WeightsError, match=r"key 'layer1\.0\.conv1\.weight' has shape"):
        build_encoder("r3m_rn50", weights=tmp_path / "r18.pt", tiny=True)


@torch.no_grad()
def test_r3m_checkpoint_layout(tmp_path):
    torch.manual_seed(2)
    src = resnet_enc.build_resnet50(tiny=True)
    ckpt = {
        "r3m": {
            **{f"module.convnet.{k}": v for k, v in src.state_dict().items()},
            "module.lang_rew.pred.0.weight": torch.zeros(3, 3),
            "module.normlayer.mean": torch.zeros(3),
        }
    }
    path = tmp_path / "model.pt"
    torch.save(ckpt, path)
    enc = build_encoder("r3m_rn50", weights=path, tiny=True)
    _same_params(enc.features.backbone, src)
    rgb, depth = example_inputs(2)
    # R3M's own forward: 0-255 input, /255, ImageNet normalisation, convnet
    img = (
        F.interpolate(
            rgb.permute(0, 3, 1, 2).float(),
            size=(224, 224),
            mode="bilinear",
            align_corners=False,
            antialias=True,
        )
        / 255.0
    )
    mean = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
    std = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    assert torch.allclose(
        enc(rgb, depth), F.normalize(src.eval()((img - mean) / std), dim=-1), atol=1e-5
    )
    bad = tmp_path / "not_r3m.pt"
    torch.save({"r3m": {"conv1.weight": torch.zeros(1)}}, bad)
    with pytest.raises(WeightsError, match="module.convnet"):
        build_encoder("r3m_rn50", weights=bad, tiny=True)


@torch.no_grad()
def test_torchvision_pth(tmp_path):
    src = resnet_enc.build_resnet50(tiny=True)
    sd = {**src.state_dict(), "fc.weight": torch.zeros(1000, 2048), "fc.bias": torch.zeros(1000)}
    path = tmp_path / "resnet50-0676ba61.pth"
    torch.save(sd, path)
    enc = build_encoder("imagenet_rn50", weights=path, tiny=True)
    _same_params(enc.features.backbone, src)


class _OpenAiLike(nn.Module):
    """Stands in for OpenAI's CLIP module: `visual.*` keys beside text-tower keys."""

    def __init__(self, visual: nn.Module):
        super().__init__()
        self.visual = visual
        self.token_embedding = nn.Embedding(10, 8)
        self.ln_final = nn.LayerNorm(8)

    def forward(self, x):
        return self.visual(x)


@torch.no_grad()
@pytest.mark.parametrize("archive", ["torchscript", "state_dict"])
def test_openai_clip_archive(tmp_path, archive):
    torch.manual_seed(3)
    visual, _ = clip_enc.build_visual(tiny=True)
    model = _OpenAiLike(visual).eval()
    path = tmp_path / "ViT-B-32.pt"
    if archive == "torchscript":  # OpenAI ships a TorchScript archive
        torch.jit.trace(model, torch.zeros(1, 3, 224, 224)).save(str(path))
    else:
        torch.save({k: v.half() for k, v in model.state_dict().items()}, path)  # fp16 like OpenAI
    enc = build_encoder("clip_vitb32", weights=path, tiny=True)
    loaded = enc.features.backbone
    for k, v in visual.state_dict().items():
        tol = 1e-2 if archive == "state_dict" else 0
        assert torch.allclose(loaded.state_dict()[k], v, atol=tol), k
    rgb, depth = example_inputs(2)
    out = F.normalize(visual(enc.features.preprocess(rgb)), dim=-1)
    if archive == "torchscript":
        assert torch.allclose(enc(rgb, depth), out, atol=1e-5)
