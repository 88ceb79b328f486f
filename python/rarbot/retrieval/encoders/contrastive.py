"""A small RGB-D CNN trained self-supervised on the buffer's own autonomous observations
(`rarbot train-encoder`): InfoNCE where the positives are two observations of the same
demonstration (one object seen from two poses) and the negatives the other demonstrations.
Needs no download; its weights are the checkpoint models/enc_<name>/encoder.pt."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from rarbot import constants as C
from rarbot.retrieval.registry import Encoder, register_encoder
from rarbot.weights.loaders import check_state_dict
from rarbot.weights.registry import WeightsError

DEPTH_SCALE_M = 0.1  # depth relative to the image median, in units of 10 cm


@dataclass(frozen=True)
class CnnConfig:
    widths: tuple[int, ...] = (32, 64, 128, 128)
    dim: int = 128
    input_size: int = 64  # images are area-resized to this first: CPU training in minutes


class RgbdCnn(nn.Module):
    def __init__(self, cfg: CnnConfig | None = None):
        super().__init__()
        cfg = cfg or CnnConfig()
        self.input_size = int(cfg.input_size)
        layers: list[nn.Module] = []
        c = 4
        for i, w in enumerate(cfg.widths):
            k = 5 if i == 0 else 3
            layers += [
                nn.Conv2d(c, w, k, stride=2, padding=k // 2, bias=False),
                nn.BatchNorm2d(w),
                nn.ReLU(inplace=True),
            ]
            c = w
        self.trunk = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Linear(c, c), nn.ReLU(inplace=True), nn.Linear(c, cfg.dim))
        self.register_buffer(
            "mean", torch.tensor([0.5, 0.5, 0.5]).view(1, 3, 1, 1), persistent=False
        )

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        x = rgb.permute(0, 3, 1, 2).float() / 255.0 - self.mean
        d = depth.unsqueeze(1)
        med = torch.quantile(d.flatten(1), 0.5, dim=1).view(-1, 1, 1, 1)
        d = ((d - med) / DEPTH_SCALE_M).clamp(-3.0, 3.0)
        x = torch.cat([x, d], dim=1)
        if x.shape[-1] != self.input_size or x.shape[-2] != self.input_size:
            x = F.interpolate(x, size=(self.input_size, self.input_size), mode="area")
        f = self.trunk(x).mean(dim=(2, 3))
        return self.head(f)


def save_checkpoint(net: RgbdCnn, cfg: CnnConfig, path: Path, meta: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(
        {
            "format": C.ENCODER_CKPT_FORMAT,
            "arch": "rgbd_cnn",
            "config": asdict(cfg),
            "state_dict": net.state_dict(),
            "meta": meta,
        },
        tmp,
    )
    tmp.replace(path)


def load_checkpoint(path: Path) -> tuple[RgbdCnn, CnnConfig]:
    if path.is_dir():
        path = path / C.ENCODER_CHECKPOINT_NAME
    if not path.is_file():
        raise WeightsError(
            f"{path}: no encoder checkpoint; train one with "
            f"`rarbot train-encoder --buffer B --out models/enc_<name>`"
        )
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(ckpt, dict) or ckpt.get("format") != C.ENCODER_CKPT_FORMAT:
        raise WeightsError(
            f"{path}: field 'format' should be {C.ENCODER_CKPT_FORMAT!r}, "
            f"got {ckpt.get('format') if isinstance(ckpt, dict) else type(ckpt).__name__!r}"
        )
    c = ckpt["config"]
    cfg = CnnConfig(widths=tuple(c["widths"]), dim=int(c["dim"]), input_size=int(c["input_size"]))
    net = RgbdCnn(cfg)
    check_state_dict(net, ckpt["state_dict"], path)
    net.load_state_dict(ckpt["state_dict"])
    return net, cfg


@register_encoder(
    "contrastive_rgbd",
    "small RGB-D CNN trained with InfoNCE on the buffer's own "
    "observations (rarbot train-encoder); random init without a checkpoint",
    needs_weights=False,
)
def contrastive_rgbd(weights: Path | None = None, tiny: bool = False) -> Encoder:
    if weights is None:
        cfg = CnnConfig(widths=(8, 16), dim=16, input_size=32) if tiny else CnnConfig()
        net = RgbdCnn(cfg)
    else:
        net, cfg = load_checkpoint(weights)
    return Encoder(net, "contrastive_rgbd", "", cfg.dim)
