"""TorchScript export of every encoder: Python eager vs TorchScript parity and the manifest
(the C++ LibTorch leg is helper align's EncoderModel gtest, which calls export_encoder)."""

from __future__ import annotations

import json
import warnings

import pytest
import torch

from rarbot.cli import main as cli_main
from rarbot.retrieval.export import example_inputs, export_encoder
from rarbot.retrieval.registry import build_encoder
from rarbot.weights.hashing import sha256_file

ENCODERS = [
    "dino_vits16",
    "dino_vits8",
    "dinov2_vits14",
    "clip_vitb32",
    "r3m_rn50",
    "colour_shape",
    "contrastive_rgbd",
]


def _load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        return torch.jit.load(str(path))


@pytest.mark.parametrize("name", ENCODERS)
def test_torchscript_matches_eager(name, tmp_path):
    manifest_path = export_encoder(name, tmp_path / f"enc_{name}", tiny=True)
    m = json.loads(manifest_path.read_text())
    enc = build_encoder(name, tiny=True)
    assert m["kind"] == "encoder" and m["format"] == "rarbot.model" and m["artifact"] == "model.ts"
    assert m["encoder"] == {"name": name, "weights_hash": enc.weights_hash, "dim": enc.dim}
    assert m["image_size"] == [128, 128]
    assert m["inputs"][0] == {"name": "rgb", "dtype": "uint8", "shape": ["B", 128, 128, 3]}
    artifact = manifest_path.parent / m["artifact"]
    assert m["sha256"] == sha256_file(artifact)
    ts = _load(artifact)
    for batch, seed in ((1, 5), (4, 6)):  # other batch sizes than the trace's
        rgb, depth = example_inputs(batch, seed=seed)
        with torch.no_grad():
            a, b = enc(rgb, depth), ts(rgb, depth)
        assert b.shape == (batch, enc.dim) and b.dtype == torch.float32
        assert torch.allclose(a, b, atol=1e-5), (a - b).abs().max()


def test_export_with_weights_records_their_hash(tmp_path):
    from rarbot.retrieval.encoders.dino import build_vit

    path = tmp_path / "w.pth"
    torch.save(build_vit("vit_small_patch16_224", 224, tiny=True).state_dict(), path)
    m = json.loads(
        export_encoder("dino_vits16", tmp_path / "out", weights=path, tiny=True).read_text()
    )
    assert m["encoder"]["weights_hash"] == sha256_file(path)


def test_export_cli(tmp_path):
    assert (
        cli_main(["export-encoder", "--encoder", "colour_shape", "--out", str(tmp_path / "e")]) == 0
    )
    assert (tmp_path / "e" / "model.ts").is_file() and (tmp_path / "e" / "manifest.json").is_file()
