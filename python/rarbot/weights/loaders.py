"""Loaders for the official checkpoint formats, into timm / open_clip / torchvision modules.

Each loader maps the official key layout with the library's own converter where one exists
(timm's checkpoint_filter_fn for DINO/DINOv2, open_clip's resize_pos_embed for CLIP), then
checks every key and shape against the module before loading, so weights of another
architecture fail with the first offending key instead of loading half a model."""

from __future__ import annotations

import pickle
import types
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path

import torch
from torch import nn

from rarbot.weights.registry import WeightsError


def check_state_dict(
    module: nn.Module,
    state_dict: Mapping[str, torch.Tensor],
    source: str | Path,
    ignore: Iterable[str] = (),
) -> None:
    """Raises WeightsError naming the first key that is missing, unexpected or of another shape."""
    ignore = set(ignore)
    expected = {k: v for k, v in module.state_dict().items() if k not in ignore}
    for key, value in state_dict.items():
        if key in ignore:
            continue
        if key not in expected:
            raise WeightsError(
                f"{source}: unexpected key {key!r} (shape {tuple(value.shape)}) "
                f"for {type(module).__name__}: weights of another architecture?"
            )
        if tuple(expected[key].shape) != tuple(value.shape):
            raise WeightsError(
                f"{source}: key {key!r} has shape {tuple(value.shape)}, the model "
                f"expects {tuple(expected[key].shape)}: weights of another architecture?"
            )
    for key, value in expected.items():
        if key not in state_dict:
            raise WeightsError(
                f"{source}: missing key {key!r} (model shape {tuple(value.shape)}) "
                f"for {type(module).__name__}: weights of another architecture?"
            )


def load_torch_file(path: str | Path) -> object:
    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"weights file {path} does not exist")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        # Some official checkpoints pickle more than tensors (argparse namespaces in DINO's
        # full training checkpoints); the user chose this file, so load it in full.
        warnings.warn(
            f"{path}: not a plain tensor checkpoint; loading with weights_only=False", stacklevel=2
        )
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise WeightsError(f"{path}: not a readable torch checkpoint ({exc})") from exc


def _float(sd: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {k: (v.float() if v.is_floating_point() else v) for k, v in sd.items()}


def load_dino(model: nn.Module, path: str | Path) -> None:
    """DINO / DINOv2 `.pth` (facebookresearch key layout) into a timm VisionTransformer. Accepts
    the released backbone files and DINO's full training checkpoints (teacher backbone)."""
    from timm.models.vision_transformer import checkpoint_filter_fn

    sd = load_torch_file(path)
    if not isinstance(sd, Mapping):
        raise WeightsError(f"{path}: expected a state dict, got {type(sd).__name__}")
    if "teacher" in sd:  # full DINO checkpoint: keep the teacher's backbone
        sd = {
            k.removeprefix("module.").removeprefix("backbone."): v
            for k, v in sd["teacher"].items()
            if not k.removeprefix("module.").startswith("head.")
        }
    key = "patch_embed.proj.weight"
    want = tuple(model.state_dict()[key].shape)
    if key in sd and tuple(sd[key].shape) != want:  # timm would silently resample the patch size
        raise WeightsError(
            f"{path}: key {key!r} has shape {tuple(sd[key].shape)}, the model "
            f"expects {want}: weights of another architecture?"
        )
    filtered = checkpoint_filter_fn(_float(sd), model)
    check_state_dict(model, filtered, path)
    model.load_state_dict(filtered, strict=True)


def load_openai_clip_visual(visual: nn.Module, path: str | Path) -> None:
    """OpenAI CLIP's TorchScript archive (ViT-B-32.pt) or a plain state dict in OpenAI key layout,
    into an open_clip VisionTransformer (the image tower; the text tower is not needed)."""
    from open_clip.model import resize_pos_embed

    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"weights file {path} does not exist")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # torch.jit deprecation notice
            sd = torch.jit.load(str(path), map_location="cpu").state_dict()
    except RuntimeError:  # not a TorchScript archive: a state dict
        sd = load_torch_file(path)
    if not isinstance(sd, Mapping):
        raise WeightsError(f"{path}: expected a TorchScript archive or state dict")
    sd = {k: v for k, v in _float(sd).items() if k.startswith("visual.")}
    if not sd:
        raise WeightsError(f"{path}: no 'visual.*' keys: not an OpenAI CLIP checkpoint")
    key = "visual.positional_embedding"
    if tuple(sd[key].shape[1:]) != tuple(visual.positional_embedding.shape[1:]):
        raise WeightsError(
            f"{path}: key {key!r} has shape {tuple(sd[key].shape)}, the model "
            f"expects {tuple(visual.positional_embedding.shape)}: another architecture?"
        )
    resize_pos_embed(sd, types.SimpleNamespace(visual=visual))  # 224 grid -> the model's grid
    sd = {k.removeprefix("visual."): v for k, v in sd.items()}
    check_state_dict(visual, sd, path)
    visual.load_state_dict(sd, strict=True)


def load_r3m(resnet: nn.Module, path: str | Path) -> None:
    """R3M's model.pt ({'r3m': state dict} with module.convnet.* keys) into a torchvision ResNet
    whose fc is Identity (R3M's convnet has no classifier)."""
    ckpt = load_torch_file(path)
    sd = ckpt.get("r3m", ckpt) if isinstance(ckpt, Mapping) else None
    if not isinstance(sd, Mapping):
        raise WeightsError(f"{path}: expected R3M's checkpoint dict with an 'r3m' state dict")
    prefix = "module.convnet."
    conv = {k[len(prefix) :]: v for k, v in sd.items() if k.startswith(prefix)}
    if not conv:
        first = next(iter(sd), None)
        raise WeightsError(
            f"{path}: no {prefix!r} keys (first key {first!r}): not an R3M checkpoint"
        )
    conv = {k: v for k, v in conv.items() if not k.startswith("fc.")}
    check_state_dict(resnet, conv, path)
    resnet.load_state_dict(_float(conv), strict=True)


def load_torchvision(resnet: nn.Module, path: str | Path) -> None:
    """A torchvision `.pth` state dict (resnet50-0676ba61.pth); the classifier fc is dropped."""
    sd = load_torch_file(path)
    if not isinstance(sd, Mapping):
        raise WeightsError(f"{path}: expected a state dict, got {type(sd).__name__}")
    sd = {k: v for k, v in sd.items() if not k.startswith("fc.")}
    check_state_dict(resnet, sd, path)
    resnet.load_state_dict(_float(sd), strict=True)
