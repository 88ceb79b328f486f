"""ResNet-50 features (global average pool, 2048-d) from torchvision's architecture: R3M's
convnet (Nair et al. 2022) and the ImageNet-supervised classifier trunk, both at 224x224."""

from __future__ import annotations

from pathlib import Path

from torch import nn
from torchvision.models.resnet import Bottleneck, ResNet, resnet50

from rarbot.retrieval.preprocessing import PreprocessConfig, RgbPreprocess
from rarbot.retrieval.registry import Encoder, RgbBackbone, register_encoder
from rarbot.weights.loaders import load_r3m, load_torchvision


def build_resnet50(tiny: bool) -> ResNet:
    # tiny: one bottleneck per stage, the same key names (layerN.0.*) and 2048-d output
    net = ResNet(Bottleneck, [1, 1, 1, 1]) if tiny else resnet50(weights=None)
    net.fc = nn.Identity()
    return net


def _resnet(name: str, loader, weights: Path | None, tiny: bool) -> Encoder:
    net = build_resnet50(tiny)
    if weights is not None:
        loader(net, weights)
    # R3M's forward takes 0-255 pixels and divides by 255 before ImageNet normalisation: the
    # same arithmetic as ImageNet preprocessing of 0-1 pixels (see PreprocessConfig.scale).
    pre = RgbPreprocess(PreprocessConfig(size=224))
    return Encoder(RgbBackbone(pre, net), name, "", 2048)


@register_encoder(
    "r3m_rn50", "R3M ResNet-50 (Ego4D, robotics-focused), 224x224", weights="r3m_rn50"
)
def r3m_rn50(weights: Path | None = None, tiny: bool = False) -> Encoder:
    return _resnet("r3m_rn50", load_r3m, weights, tiny)


@register_encoder(
    "imagenet_rn50", "torchvision ResNet-50 (ImageNet supervised), 224x224", weights="imagenet_rn50"
)
def imagenet_rn50(weights: Path | None = None, tiny: bool = False) -> Encoder:
    return _resnet("imagenet_rn50", load_torchvision, weights, tiny)
