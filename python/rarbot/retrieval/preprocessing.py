"""Per-encoder image preprocessing as a torch module, so that it is traced into the exported
TorchScript and the C++ runtime feeds raw camera images (u8 HWC RGB, f32 depth in metres)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
OPENAI_CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
OPENAI_CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


@dataclass(frozen=True)
class PreprocessConfig:
    size: int  # square input resolution of the backbone
    mean: tuple[float, float, float] = IMAGENET_MEAN
    std: tuple[float, float, float] = IMAGENET_STD
    interpolation: str = "bilinear"  # "bicubic" for CLIP, as OpenAI's transform
    # Range the pixels are scaled to before mean/std. 1.0 for all official models: R3M takes
    # 0-255 input and divides by 255 itself before its ImageNet normalisation layer, which is
    # the same arithmetic, done here once.
    scale: float = 1.0


class RgbPreprocess(nn.Module):
    """u8 [B,H,W,3] -> f32 [B,3,size,size], resized and normalised."""

    def __init__(self, cfg: PreprocessConfig):
        super().__init__()
        self.size = int(cfg.size)
        self.interpolation = cfg.interpolation
        self.scale = float(cfg.scale)
        self.register_buffer(
            "mean", torch.tensor(cfg.mean).view(1, 3, 1, 1) * cfg.scale, persistent=False
        )
        self.register_buffer(
            "std", torch.tensor(cfg.std).view(1, 3, 1, 1) * cfg.scale, persistent=False
        )

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        x = rgb.permute(0, 3, 1, 2).float() * (self.scale / 255.0)
        if x.shape[-2] != self.size or x.shape[-1] != self.size:
            x = F.interpolate(
                x,
                size=(self.size, self.size),
                mode=self.interpolation,
                align_corners=False,
                antialias=True,
            )
        return (x - self.mean) / self.std


def check_images(rgb: torch.Tensor, depth: torch.Tensor) -> None:
    """Clear errors for the encoder contract (eager mode; TorchScript checks shapes itself)."""
    if rgb.dtype != torch.uint8 or rgb.dim() != 4 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb: expected uint8 [B,H,W,3], got {rgb.dtype} {tuple(rgb.shape)}")
    if (
        depth.dtype != torch.float32
        or depth.dim() != 3
        or tuple(depth.shape) != tuple(rgb.shape[:3])
    ):
        raise ValueError(
            f"depth: expected float32 [B,H,W]={tuple(rgb.shape[:3])}, "
            f"got {depth.dtype} {tuple(depth.shape)}"
        )
