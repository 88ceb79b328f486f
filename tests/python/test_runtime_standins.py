"""rarbot.testing.standin_models: the manifests it writes are the ones the C++ loaders read
(sha256 of the artefact, the contract's shapes), and the scripted stand-ins equal their eager
modules (the servo-step benchmark compares the two)."""

from __future__ import annotations

import hashlib
import json

import pytest
import torch

from rarbot.testing.standin_models import (
    STANDIN_DIM,
    STANDIN_SIZE,
    export_resnet18_standins,
)


@pytest.mark.slow  # two ResNet-18s scripted and run: ~10 s on 2 busy cores
def test_resnet18_standins_match_their_exports(tmp_path):
    enc, ali = export_resnet18_standins(tmp_path)
    for name, kind in (("encoder", "encoder"), ("align", "alignment")):
        manifest = json.loads((tmp_path / name / "manifest.json").read_text())
        artefact = (tmp_path / name / "model.ts").read_bytes()
        assert manifest["kind"] == kind and manifest["format"] == "rarbot.model"
        assert manifest["sha256"] == hashlib.sha256(artefact).hexdigest()
        assert manifest["image_size"] == [STANDIN_SIZE, STANDIN_SIZE]
    assert json.loads((tmp_path / "encoder" / "manifest.json").read_text())["encoder"]["dim"] == (
        STANDIN_DIM
    )
    g = torch.Generator().manual_seed(0)
    rgb = torch.randint(0, 256, (1, STANDIN_SIZE, STANDIN_SIZE, 3), dtype=torch.uint8, generator=g)
    depth = 0.3 + 0.2 * torch.rand(1, STANDIN_SIZE, STANDIN_SIZE, generator=g)
    with torch.no_grad():
        f = enc(rgb, depth)
        assert f.shape == (1, STANDIN_DIM)
        assert torch.allclose(f.norm(dim=1), torch.ones(1))
        ts_enc = torch.jit.load(str(tmp_path / "encoder" / "model.ts"))
        assert torch.allclose(ts_enc(rgb, depth), f, atol=1e-5)
        d = ali(rgb, depth, rgb.flip(1), depth.flip(1))
        ts_ali = torch.jit.load(str(tmp_path / "align" / "model.ts"))
        assert d.shape == (1, 4)
        assert torch.allclose(ts_ali(rgb, depth, rgb.flip(1), depth.flip(1)), d, atol=1e-5)
