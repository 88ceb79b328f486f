"""The official weight files rarbot's encoders can load: where each comes from, its sha256 and
where it lives on this machine (~/.cache/rarbot/weights or $RARBOT_WEIGHTS_DIR).

A sha256 is written here only where the authors publish it (OpenAI puts it in the CLIP URL;
torchvision puts its first 8 hex digits in the file name); for the others it is None. Files
without a full published digest are checked against the weights lock instead (rarbot.weights.lock:
the digest recorded at the first download or first use); `resolve` checks at every load."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from rarbot import constants as C


@dataclass(frozen=True)
class WeightsFile:
    name: str  # registry key, the argument of `rarbot weights fetch NAME`
    encoder: str  # the encoder (rarbot.retrieval registry name) these weights are for
    filename: str  # file name under the weights directory
    url: str
    format: str  # "dino_pth", "dinov2_pth", "openai_clip_ts", "r3m_pt", "torchvision_pth"
    sha256: str | None = None  # full hex digest where published, else None
    sha256_prefix: str | None = None  # published leading hex digits (torchvision naming)
    note: str = ""


_FILES = [
    WeightsFile(
        "dino_vits16",
        "dino_vits16",
        "dino_deitsmall16_pretrain.pth",
        "https://dl.fbaipublicfiles.com/dino/dino_deitsmall16_pretrain/dino_deitsmall16_pretrain.pth",
        "dino_pth",
        note="DINO ViT-S/16 backbone (Caron et al. 2021); the paper's choice",
    ),
    WeightsFile(
        "dino_vits8",
        "dino_vits8",
        "dino_deitsmall8_pretrain.pth",
        "https://dl.fbaipublicfiles.com/dino/dino_deitsmall8_pretrain/dino_deitsmall8_pretrain.pth",
        "dino_pth",
        note="DINO ViT-S/8 backbone",
    ),
    WeightsFile(
        "dino_vitb16",
        "dino_vitb16",
        "dino_vitbase16_pretrain.pth",
        "https://dl.fbaipublicfiles.com/dino/dino_vitbase16_pretrain/dino_vitbase16_pretrain.pth",
        "dino_pth",
        note="DINO ViT-B/16 backbone",
    ),
    WeightsFile(
        "dinov2_vits14",
        "dinov2_vits14",
        "dinov2_vits14_pretrain.pth",
        "https://dl.fbaipublicfiles.com/dinov2/dinov2_vits14/dinov2_vits14_pretrain.pth",
        "dinov2_pth",
        note="DINOv2 ViT-S/14 backbone (no registers)",
    ),
    WeightsFile(
        "clip_vitb32",
        "clip_vitb32",
        "ViT-B-32.pt",
        "https://openaipublic.azureedge.net/clip/models/"
        "40d365715913c9da98579312b702a82c18be219cc2a73407c4526f58eba950af/ViT-B-32.pt",
        "openai_clip_ts",
        sha256="40d365715913c9da98579312b702a82c18be219cc2a73407c4526f58eba950af",
        note="OpenAI CLIP ViT-B/32 TorchScript archive (the sha256 is part of the URL)",
    ),
    WeightsFile(
        "r3m_rn50",
        "r3m_rn50",
        "r3m_50_model.pt",
        "https://drive.google.com/uc?export=download&id=1Xu0ssuG0N1zjZS54wmWzJ7-nb0-7XzbA",
        "r3m_pt",
        note="R3M ResNet-50 (Nair et al. 2022), facebookresearch/r3m's r3m_50/model.pt on "
        "Google Drive; Drive may answer with a confirmation page for large files: "
        "then download it in a browser and place it under the name shown",
    ),
    WeightsFile(
        "imagenet_rn50",
        "imagenet_rn50",
        "resnet50-0676ba61.pth",
        "https://download.pytorch.org/models/resnet50-0676ba61.pth",
        "torchvision_pth",
        sha256_prefix="0676ba61",
        note="torchvision ResNet-50 IMAGENET1K_V1",
    ),
]
WEIGHTS: dict[str, WeightsFile] = {w.name: w for w in _FILES}


class WeightsError(RuntimeError):
    """A weight file is missing, corrupt or of the wrong architecture."""


def weights_dir() -> Path:
    return Path(os.environ.get(C.WEIGHTS_DIR_ENV) or C.WEIGHTS_DEFAULT_DIR).expanduser()


def get_weights_file(name: str) -> WeightsFile:
    try:
        return WEIGHTS[name]
    except KeyError:
        raise WeightsError(
            f"unknown weights {name!r}; known: {', '.join(sorted(WEIGHTS))}"
        ) from None


def weights_for_encoder(encoder: str) -> WeightsFile | None:
    for w in _FILES:
        if w.encoder == encoder:
            return w
    return None


def local_path(name: str) -> Path:
    """Where the official file `name` is expected on this machine (it may not exist)."""
    return weights_dir() / get_weights_file(name).filename


def resolve(name: str) -> Path:
    """The local path of the official file `name`, its sha256 checked against the published digest
    and/or the weights lock (rarbot.weights.lock.verify: WeightsDigestError on a mismatch); a clear
    error saying where to put it if absent."""
    w = get_weights_file(name)
    path = local_path(name)
    if not path.is_file():
        raise WeightsError(
            f"weights {name!r} not found: expected the file {path} ({w.note or w.format}).\n"
            f"  Download it with:  rarbot weights fetch {name}\n"
            f"  or put {w.filename} from {w.url} in {path.parent} "
            f"(the directory is ${C.WEIGHTS_DIR_ENV}, default {C.WEIGHTS_DEFAULT_DIR})."
        )
    from rarbot.weights.lock import verify  # lock imports this module

    verify(name, path)
    return path
