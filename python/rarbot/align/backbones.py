"""Frozen image backbones for the alignment network: construction and loading of official
weights from local files (no downloads happen here).

- resnet50-frozen / resnet18-frozen: torchvision ResNets; weights in torchvision's state-dict
  format (e.g. resnet50-0676ba61.pth, `rarbot weights fetch imagenet_rn50`).
- efficientnet-lite0-frozen: timm's tf_efficientnet_lite0 with the ImageNet weights shipped in
  a PyPI wheel, so it works offline (rarbot.weights.efficientnet_lite0, shared with retrieval).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

from rarbot.weights import efficientnet_lite0 as effnet_lite0
from rarbot.weights.hashing import sha256_file

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass
class Backbone:
    trunk: nn.Module  # image [B,3,H,W] (normalised) -> feature map [B,C,h,w]
    channels: int
    mean: tuple[float, float, float]
    std: tuple[float, float, float]
    weights_path: str | None
    weights_hash: str  # sha256[:16] of the weights file, or "random-seed<k>"
    weights_random: bool


class EfficientNetTrunk(nn.Module):
    def __init__(self, model: nn.Module):
        super().__init__()
        self.model = model

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.model.forward_features(x)


def file_hash(path: str | Path) -> str:
    return sha256_file(path)[:16]


def _load_state_dict(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: backbone weights file does not exist")
    sd = torch.load(path, map_location="cpu", weights_only=True)
    if isinstance(sd, dict) and "state_dict" in sd and isinstance(sd["state_dict"], dict):
        sd = sd["state_dict"]
    if not isinstance(sd, dict):
        raise ValueError(f"{path}: expected a state dict (mapping of parameter names to tensors)")
    return sd


def _warn_random(name: str) -> None:
    warnings.warn(
        f"alignment backbone {name!r} is FROZEN but has NO pretrained weights: its features are "
        "RANDOM. Pass --weights PATH (torchvision format) for the paper's setting. This is "
        "recorded as weights_random=true in the manifest and metrics.",
        UserWarning,
        stacklevel=3,
    )


def default_resnet50_weights() -> Path | None:
    """The ImageNet ResNet-50 from rarbot's weights registry if it was fetched, checked against its
    published sha256 prefix and the weights lock (a changed file raises WeightsError: it must not
    quietly become random weights)."""
    from rarbot.weights import registry

    p = registry.local_path("imagenet_rn50")
    return registry.resolve("imagenet_rn50") if p.is_file() else None


def build_backbone(
    name: str, weights: str | None, seed: int, skip_weights: bool = False
) -> Backbone:
    """skip_weights: build the architecture only (a checkpoint restores the weights)."""
    torch.manual_seed(seed)  # random (unweighted) backbones are reproducible from the seed
    if name in ("resnet50-frozen", "resnet18-frozen"):
        import torchvision

        arch = name.split("-")[0]
        net = getattr(torchvision.models, arch)(weights=None)
        path = weights
        if path is None and arch == "resnet50" and not skip_weights:
            p = default_resnet50_weights()
            path = str(p) if p else None
        if skip_weights:
            path = None
        elif path is not None:
            from rarbot.weights import lock

            # an official file passed by its path is checked as the default one is (by resolve)
            if weights is not None and (official := lock.official_name_of(path)) is not None:
                lock.verify(official, path)
            sd = _load_state_dict(path)
            missing, unexpected = net.load_state_dict(sd, strict=False)
            missing = [k for k in missing if not k.startswith("fc.")]
            if missing or unexpected:
                raise ValueError(
                    f"{path}: not a torchvision {arch} state dict (missing {missing[:5]}, unexpected {list(unexpected)[:5]})"
                )
        else:
            _warn_random(name)
        trunk = nn.Sequential(
            net.conv1,
            net.bn1,
            net.relu,
            net.maxpool,
            net.layer1,
            net.layer2,
            net.layer3,
            net.layer4,
        )
        channels = 2048 if arch == "resnet50" else 512
        return Backbone(
            trunk,
            channels,
            IMAGENET_MEAN,
            IMAGENET_STD,
            path,
            file_hash(path) if path else f"random-seed{seed}",
            path is None,
        )
    if name == "efficientnet-lite0-frozen":
        path = None if skip_weights else (weights or effnet_lite0.wheel_weights())
        model = effnet_lite0.create_model(path)
        if path is None and not skip_weights:
            _warn_random(name)
        cfg = model.pretrained_cfg
        return Backbone(
            EfficientNetTrunk(model),
            model.num_features,
            tuple(cfg["mean"]),
            tuple(cfg["std"]),
            str(path) if path else None,
            file_hash(path) if path else f"random-seed{seed}",
            path is None,
        )
    raise ValueError(f"unknown frozen backbone {name!r}")
