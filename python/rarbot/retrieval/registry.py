"""Encoder registry: `@register_encoder("name")` on a builder makes the encoder available to
feature extraction, evaluation, export and the CLI by name, with nothing else to edit.

A builder takes (weights, tiny) and returns an `Encoder`: a module with
forward(rgb u8[B,H,W,3], depth f32[B,H,W]) -> f32[B,D], L2-normalised, plus the metadata
(name, weights_hash, dim) that keys its features in the buffer."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from rarbot import constants as C
from rarbot.retrieval.preprocessing import check_images


class UnknownEncoderError(KeyError):
    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


class Encoder(nn.Module):
    """Any feature extractor, wrapped to the runtime contract."""

    def __init__(
        self,
        features: nn.Module,
        name: str,
        weights_hash: str,
        dim: int,
        image_size: int = C.IMAGE_SIZE,
    ):
        super().__init__()
        self.features = features  # (rgb u8 [B,H,W,3], depth f32 [B,H,W]) -> f32 [B,D]
        self.name = name
        self.weights_hash = weights_hash
        self.dim = int(dim)
        self.image_size = int(image_size)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.features(rgb, depth).float(), dim=-1, eps=1e-12)

    @torch.no_grad()
    def encode(self, rgb, depth) -> torch.Tensor:
        """Checked eager call on numpy or torch input."""
        rgb = torch.as_tensor(rgb)
        depth = torch.as_tensor(depth)
        check_images(rgb, depth)
        return self.eval()(rgb, depth)


class RgbBackbone(nn.Module):
    """Preprocess RGB then run an image backbone that returns one vector per image."""

    def __init__(self, preprocess: nn.Module, backbone: nn.Module):
        super().__init__()
        self.preprocess = preprocess
        self.backbone = backbone

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        return self.backbone(self.preprocess(rgb))


Builder = Callable[..., Encoder]


@dataclass(frozen=True)
class EncoderSpec:
    name: str
    builder: Builder
    description: str
    weights: str | None  # rarbot.weights registry name of the official file, if any
    needs_weights: bool  # False: meaningful without any download (hand-crafted, bundled)
    # What a build without a weights file loads when it is not random init (e.g. weights that
    # ship inside a PyPI wheel); shown in reports instead of "random-init".
    bundled: str = ""


_REGISTRY: dict[str, EncoderSpec] = {}


def register_encoder(
    name: str,
    description: str = "",
    weights: str | None = None,
    needs_weights: bool = True,
    bundled: str = "",
) -> Callable[[Builder], Builder]:
    def wrap(builder: Builder) -> Builder:
        if name in _REGISTRY:
            raise ValueError(f"encoder {name!r} registered twice")
        _REGISTRY[name] = EncoderSpec(
            name,
            builder,
            description or (builder.__doc__ or "").strip(),
            weights,
            needs_weights,
            bundled,
        )
        return builder

    return wrap


def _ensure_builtin() -> None:
    import rarbot.retrieval.encoders  # noqa: F401  (registers the built-in encoders)


def available_encoders() -> list[str]:
    _ensure_builtin()
    return sorted(_REGISTRY)


def get_spec(name: str) -> EncoderSpec:
    _ensure_builtin()
    if name not in _REGISTRY:
        raise UnknownEncoderError(
            f"unknown encoder {name!r}; available: {', '.join(sorted(_REGISTRY))}"
        )
    return _REGISTRY[name]


def resolve_weights(spec: EncoderSpec, weights: str | Path | None) -> Path | None:
    """None -> random init; "official" -> the registry's file (clear error if absent); a path."""
    if weights is None:
        return None
    if str(weights) == C.WEIGHTS_OFFICIAL:
        if spec.weights is None:
            raise ValueError(f"encoder {spec.name!r} has no official weights; pass a file")
        from rarbot.weights.registry import resolve

        return resolve(spec.weights)
    path = Path(weights).expanduser()
    if path.is_dir() and (path / C.ENCODER_CHECKPOINT_NAME).is_file():  # models/enc_<name>/
        path = path / C.ENCODER_CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"weights file {path} for encoder {spec.name!r} does not exist")
    from rarbot.weights import lock

    if (official := lock.official_name_of(path)) is not None:  # the official file, by its path
        lock.verify(official, path)
    return path


def weights_hash_of(path: Path | None, name: str, tiny: bool, seed: int = 0) -> str:
    """sha256 of the weight file; for random init, of a description of the init."""
    if path is not None:
        from rarbot.weights.hashing import sha256_file

        return sha256_file(path)
    return hashlib.sha256(f"{name}:random-init:seed={seed}:tiny={tiny}".encode()).hexdigest()


def build_encoder(
    name: str, weights: str | Path | None = None, tiny: bool = False, seed: int = 0
) -> Encoder:
    """The encoder `name` in eval mode. weights: None (random init, seeded), "official" or a path.
    tiny: a 2-block configuration with the same key layout, for tests only."""
    spec = get_spec(name)
    path = resolve_weights(spec, weights)
    with torch.random.fork_rng(devices=[]):  # seeded init without touching the caller's RNG
        torch.manual_seed(seed)
        enc = spec.builder(weights=path, tiny=tiny)
    enc.weights_hash = (
        weights_hash_of(path, name, tiny, seed) if enc.weights_hash == "" else enc.weights_hash
    )
    return enc.eval()
