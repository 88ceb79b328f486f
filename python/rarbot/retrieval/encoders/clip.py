"""CLIP ViT-B/32 image tower (open_clip's VisionTransformer, QuickGELU as OpenAI's) with the
OpenAI weights; the feature is the projected image embedding (512-d) at 224x224, bicubic."""

from __future__ import annotations

from pathlib import Path

from open_clip.model import CLIPVisionCfg, _build_vision_tower

from rarbot.retrieval.preprocessing import (
    OPENAI_CLIP_MEAN,
    OPENAI_CLIP_STD,
    PreprocessConfig,
    RgbPreprocess,
)
from rarbot.retrieval.registry import Encoder, RgbBackbone, register_encoder
from rarbot.weights.loaders import load_openai_clip_visual

VITB32 = dict(embed_dim=512, layers=12, width=768, patch_size=32, image_size=224)
TINY = dict(embed_dim=32, layers=2, width=64, patch_size=32, image_size=224)  # tests only


def build_visual(tiny: bool):
    cfg = dict(TINY if tiny else VITB32)
    embed_dim = cfg.pop("embed_dim")
    return _build_vision_tower(embed_dim, CLIPVisionCfg(**cfg), quick_gelu=True), embed_dim


@register_encoder(
    "clip_vitb32", "OpenAI CLIP ViT-B/32 image embedding, 224x224", weights="clip_vitb32"
)
def clip_vitb32(weights: Path | None = None, tiny: bool = False) -> Encoder:
    visual, dim = build_visual(tiny)
    if weights is not None:
        load_openai_clip_visual(visual, weights)
    pre = RgbPreprocess(
        PreprocessConfig(
            size=224, mean=OPENAI_CLIP_MEAN, std=OPENAI_CLIP_STD, interpolation="bicubic"
        )
    )
    return Encoder(RgbBackbone(pre, visual), "clip_vitb32", "", dim)
