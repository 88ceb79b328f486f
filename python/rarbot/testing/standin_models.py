"""TorchScript models with rarbot manifests for tests and benchmarks, written the way the real
exports are (python/rarbot/align/export.py, python/rarbot/retrieval/export.py) so that the C++
loaders (rarbot::AlignmentModel, rarbot::EncoderModel) read them unchanged.

- write_model: any scripted module + its manifest (the one place this is written for stand-ins;
  tests/cpp/runtime/make_test_models.py uses it for the analytic test models).
- ResNet18Encoder / ResNet18Aligner: random-weight ResNet-18 stand-ins of the deployment
  contract at 128x128 RGB-D (4 and 8 input channels), the compute of a full-size aligner.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from rarbot import constants as C
from rarbot.weights.hashing import sha256_file

STANDIN_SIZE, STANDIN_DIM = C.IMAGE_SIZE, 256


def spec(name: str, dtype: str, shape: list) -> dict:
    return {"name": name, "dtype": dtype, "shape": shape}


def alignment_io(size: int) -> tuple[list[dict], list[dict]]:
    """(inputs, outputs) of the alignment contract at size x size."""
    rgb, depth = ["B", size, size, 3], ["B", size, size]
    inputs = [
        spec("rgb_live", "uint8", rgb),
        spec("depth_live", "float32", depth),
        spec("rgb_goal", "uint8", rgb),
        spec("depth_goal", "float32", depth),
    ]
    return inputs, [spec("displacement", "float32", ["B", 4])]


def encoder_io(size: int, dim: int) -> tuple[list[dict], list[dict]]:
    """(inputs, outputs) of the encoder contract at size x size, dim features."""
    rgb, depth = ["B", size, size, 3], ["B", size, size]
    return (
        [spec("rgb", "uint8", rgb), spec("depth", "float32", depth)],
        [spec("features", "float32", ["B", dim])],
    )


def policy_io(size: int) -> tuple[list[dict], list[dict]]:
    """(inputs, outputs) of the policy contract (kind "policy") at size x size."""
    rgb, depth = ["B", size, size, 3], ["B", size, size]
    return (
        [spec("rgb", "uint8", rgb), spec("depth", "float32", depth)],
        [spec("twist", "float32", ["B", 6]), spec("gripper", "float32", ["B", 1])],
    )


def write_model(
    module: torch.nn.Module,
    out: Path,
    kind: str,
    size: int,
    inputs: list[dict],
    outputs: list[dict],
    encoder: dict | None = None,
    config_hash: str = "standin",
    extra: dict | None = None,
) -> Path:
    """Scripts `module` to out/model.ts and writes out/manifest.json; returns out. `extra`: more
    manifest fields (e.g. {"goal_conditioned": False}, {"policy": {"method": "bc", "dt": 0.05}})."""
    out.mkdir(parents=True, exist_ok=True)
    artifact = out / C.MODEL_ARTIFACT_NAME
    torch.jit.script(module.eval()).save(str(artifact))
    manifest = {
        "format": "rarbot.model",
        "kind": kind,
        "name": out.name,
        "artifact": C.MODEL_ARTIFACT_NAME,
        "sha256": sha256_file(artifact),
        "config_hash": config_hash,
        "image_size": [size, size],
        "inputs": inputs,
        "outputs": outputs,
    }
    if encoder:
        manifest["encoder"] = encoder
    manifest.update(extra or {})
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return out


def _resnet18(in_channels: int, outputs: int) -> torch.nn.Module:
    import torchvision

    net = torchvision.models.resnet18(num_classes=outputs)
    net.conv1 = torch.nn.Conv2d(in_channels, 64, 7, 2, 3, bias=False)
    return net


def _rgbd(rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
    return torch.cat([rgb.permute(0, 3, 1, 2).float() / 255.0, depth.unsqueeze(1)], dim=1)


class ResNet18Encoder(torch.nn.Module):
    """RGB-D (4 channels) -> L2-normalised STANDIN_DIM features."""

    def __init__(self, dim: int = STANDIN_DIM):
        super().__init__()
        self.net = _resnet18(4, dim)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        return torch.nn.functional.normalize(self.net(_rgbd(rgb, depth)), dim=1)


class ResNet18Aligner(torch.nn.Module):
    """Live and goal RGB-D stacked (8 channels) -> d^E (4), scaled to centimetres."""

    def __init__(self):
        super().__init__()
        self.net = _resnet18(8, 4)

    def forward(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        x = torch.cat([_rgbd(rgb_live, depth_live), _rgbd(rgb_goal, depth_goal)], dim=1)
        return self.net(x) * 0.01


def export_resnet18_standins(root: Path, seed: int = 0) -> tuple[ResNet18Encoder, ResNet18Aligner]:
    """Writes root/encoder and root/align; returns the eager modules (eval mode)."""
    torch.manual_seed(seed)
    enc, ali = ResNet18Encoder().eval(), ResNet18Aligner().eval()
    write_model(
        enc,
        root / "encoder",
        "encoder",
        STANDIN_SIZE,
        *encoder_io(STANDIN_SIZE, STANDIN_DIM),
        encoder={"name": "standin_rn18", "weights_hash": "0" * 16, "dim": STANDIN_DIM},
    )
    write_model(ali, root / "align", "alignment", STANDIN_SIZE, *alignment_io(STANDIN_SIZE))
    return enc, ali
