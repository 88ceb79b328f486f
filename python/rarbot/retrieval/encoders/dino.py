"""DINO ViT-S/16 (the paper's choice), ViT-S/8, ViT-B/16 and DINOv2 ViT-S/14, as timm
VisionTransformers. The feature is the final-norm CLS token. DINO's ViTs run at the buffer's
native 128x128 with the 224 positional embedding resampled by timm (checkpoint_filter_fn ->
resample_abs_pos_embed); DINOv2's 14-pixel patches take 224 input (16x16 grid, resampled from 37x37)."""

from __future__ import annotations

from pathlib import Path

import timm

from rarbot import constants as C
from rarbot.retrieval.preprocessing import PreprocessConfig, RgbPreprocess
from rarbot.retrieval.registry import Encoder, RgbBackbone, register_encoder
from rarbot.weights.loaders import load_dino

TINY = dict(depth=2, embed_dim=48, num_heads=2)  # same key layout, tests only


def build_vit(timm_name: str, img_size: int, tiny: bool, **kwargs):
    return timm.create_model(
        timm_name,
        pretrained=False,
        num_classes=0,
        img_size=img_size,
        **(TINY if tiny else {}),
        **kwargs,
    )


def _dino(name: str, timm_name: str, size: int, weights: Path | None, tiny: bool, **kw) -> Encoder:
    vit = build_vit(timm_name, size, tiny, **kw)
    if weights is not None:
        load_dino(vit, weights)
    pre = RgbPreprocess(PreprocessConfig(size=size))
    return Encoder(RgbBackbone(pre, vit), name, "", vit.num_features)


@register_encoder(
    "dino_vits16", "DINO ViT-S/16 CLS token at 128x128 (the paper's choice)", weights="dino_vits16"
)
def dino_vits16(weights: Path | None = None, tiny: bool = False) -> Encoder:
    return _dino("dino_vits16", "vit_small_patch16_224", C.IMAGE_SIZE, weights, tiny)


@register_encoder("dino_vits8", "DINO ViT-S/8 CLS token at 128x128", weights="dino_vits8")
def dino_vits8(weights: Path | None = None, tiny: bool = False) -> Encoder:
    return _dino("dino_vits8", "vit_small_patch8_224", C.IMAGE_SIZE, weights, tiny)


@register_encoder("dino_vitb16", "DINO ViT-B/16 CLS token at 128x128", weights="dino_vitb16")
def dino_vitb16(weights: Path | None = None, tiny: bool = False) -> Encoder:
    return _dino("dino_vitb16", "vit_base_patch16_224", C.IMAGE_SIZE, weights, tiny)


@register_encoder("dinov2_vits14", "DINOv2 ViT-S/14 CLS token at 224x224", weights="dinov2_vits14")
def dinov2_vits14(weights: Path | None = None, tiny: bool = False) -> Encoder:
    return _dino("dinov2_vits14", "vit_small_patch14_dinov2", 224, weights, tiny)
