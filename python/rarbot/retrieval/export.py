"""Export an encoder to TorchScript for the C++ runtime: preprocessing inside (u8 HWC RGB +
f32 depth in, L2-normalised features out), plus models/<name>/manifest.json
(docs/architecture.md). Stable entry point for the C++ tests: export_encoder(name, out_dir,
weights=None, tiny=False)."""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path

import torch

from rarbot import constants as C
from rarbot.retrieval.registry import Encoder, build_encoder
from rarbot.weights.hashing import sha256_file


def example_inputs(
    batch: int = 2, size: int = C.IMAGE_SIZE, seed: int = 0
) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    rgb = torch.randint(0, 256, (batch, size, size, 3), dtype=torch.uint8, generator=g)
    depth = 0.4 + 0.2 * torch.rand(batch, size, size, generator=g)
    return rgb, depth


def to_torchscript(encoder: Encoder) -> torch.jit.ScriptModule:
    """Traced (timm / open_clip models are not all scriptable); checked at another batch size."""
    encoder = encoder.eval()
    rgb, depth = example_inputs(2, encoder.image_size)
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # torch.jit is what LibTorch loads
        warnings.simplefilter("ignore", torch.jit.TracerWarning)  # shape asserts in timm/open_clip
        ts = torch.jit.trace(encoder, (rgb, depth), check_trace=False)
        rgb3, depth3 = example_inputs(3, encoder.image_size, seed=1)
        diff = (ts(rgb3, depth3) - encoder(rgb3, depth3)).abs().max().item()
    if diff > 1e-4:
        raise RuntimeError(
            f"traced encoder {encoder.name!r} differs from eager by {diff} at batch 3"
        )
    return ts


def export_encoder(
    name: str,
    out_dir: str | Path,
    weights: str | Path | None = None,
    tiny: bool = False,
    encoder: Encoder | None = None,
    aoti: bool = False,
    aoti_threads: int = 1,
) -> Path:
    """Writes out_dir/model.ts and out_dir/manifest.json; returns the manifest path. aoti: also
    an AOTInductor package for batch 1, out_dir/model.pt2, named by the manifest's `backend`
    (rarbot.retrieval.export_aoti; compiled for `aoti_threads` threads, tens of seconds)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    enc = encoder if encoder is not None else build_encoder(name, weights=weights, tiny=tiny)
    ts = to_torchscript(enc)
    artifact = out_dir / C.MODEL_ARTIFACT_NAME
    tmp = artifact.with_name(artifact.name + ".tmp")
    ts.save(str(tmp))
    os.replace(tmp, artifact)
    size = enc.image_size
    config = {"encoder": enc.name, "weights_hash": enc.weights_hash, "tiny": bool(tiny)}
    manifest = {
        "format": "rarbot.model",
        "kind": C.MODEL_KIND_ENCODER,
        "name": out_dir.name,
        "artifact": C.MODEL_ARTIFACT_NAME,
        "sha256": sha256_file(artifact),
        "config_hash": hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest(),
        "image_size": [size, size],
        "inputs": [
            {"name": "rgb", "dtype": "uint8", "shape": ["B", size, size, 3]},
            {"name": "depth", "dtype": "float32", "shape": ["B", size, size]},
        ],
        "outputs": [{"name": "features", "dtype": "float32", "shape": ["B", enc.dim]}],
        "encoder": {"name": enc.name, "weights_hash": enc.weights_hash, "dim": enc.dim},
    }
    path = out_dir / C.MODEL_MANIFEST_NAME
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    if aoti:
        from rarbot.retrieval.export_aoti import add_aoti_package

        checks = [example_inputs(1, size, seed=k) for k in (0, 1)]
        add_aoti_package(enc, out_dir, checks, threads=aoti_threads)
    return path
