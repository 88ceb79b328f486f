"""rarbot._core.AlignmentModel / EncoderModel: the LibTorch loaders the C++ runtime uses, called
from Python. Three-way parity on the same inputs (Python eager, TorchScript in Python, LibTorch
in C++) within 1e-5, and clear errors for bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from rarbot import _core
from rarbot import constants as C
from rarbot.align.config import AlignConfig
from rarbot.align.export import export_network
from rarbot.align.model import build_network
from rarbot.retrieval.export import export_encoder
from rarbot.retrieval.registry import build_encoder

SIZE = 32


def _images(n: int, size: int = SIZE, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [
        (
            rng.integers(0, 256, (size, size, 3), dtype=np.uint8),
            (0.3 + 0.4 * rng.random((size, size))).astype(np.float32),
        )
        for _ in range(n)
    ]


@pytest.fixture(scope="module")
def align_dir(tmp_path_factory):
    cfg = AlignConfig.from_dict(
        {
            "image_size": SIZE,
            "model": {"backbone": "compact-cnn", "compact_channels": [4, 8], "hidden": [16]},
        }
    )
    torch.manual_seed(0)
    net, info = build_network(cfg)
    out = tmp_path_factory.mktemp("align")
    export_network(net, cfg, info, out)
    return out, net.eval()


def test_alignment_three_way_parity(align_dir):
    out, net = align_dir
    ts = torch.jit.load(str(out / C.MODEL_ARTIFACT_NAME))
    cpp = _core.AlignmentModel.load(out, threads=1)
    assert cpp.manifest["kind"] == "alignment"
    (rl, dl), (rg, dg) = _images(2)
    args = [torch.from_numpy(a)[None] for a in (rl, dl, rg, dg)]
    with torch.no_grad():
        eager = net(*args)[0].numpy()
        script = ts(*args)[0].numpy()
    d = cpp.predict(_core.RgbdImage(rl, dl), _core.RgbdImage(rg, dg)).to_numpy()
    np.testing.assert_allclose(script, eager, atol=1e-5)
    np.testing.assert_allclose(d, eager, atol=1e-5)
    batch = cpp.predict_batch([_core.RgbdImage(rl, dl)] * 2, [_core.RgbdImage(rg, dg)] * 2)
    np.testing.assert_allclose(batch[1].to_numpy(), eager, atol=1e-5)


def test_encoder_three_way_parity(tmp_path):
    enc = build_encoder("contrastive_rgbd", tiny=True)
    export_encoder("contrastive_rgbd", tmp_path, tiny=True, encoder=enc)
    ts = torch.jit.load(str(tmp_path / C.MODEL_ARTIFACT_NAME))
    cpp = _core.EncoderModel.load(tmp_path, threads=1)
    assert cpp.encoder_name == "contrastive_rgbd" and cpp.weights_hash == enc.weights_hash
    ((rgb, depth),) = _images(1, size=C.IMAGE_SIZE)
    x = (torch.from_numpy(rgb)[None], torch.from_numpy(depth)[None])
    with torch.no_grad():
        eager = enc(*x)[0].numpy()
        script = ts(*x)[0].numpy()
    f = cpp.encode(_core.RgbdImage(rgb, depth))
    assert f.shape == (cpp.dim,) and f.dtype == np.float32
    np.testing.assert_allclose(script, eager, atol=1e-5)
    np.testing.assert_allclose(f, eager, atol=1e-5)


def test_bad_input_names_what_is_wrong(align_dir, tmp_path):
    out, _ = align_dir
    cpp = _core.AlignmentModel.load(out)
    ((rl, dl),) = _images(1, size=SIZE + 8)
    ((rg, dg),) = _images(1)
    with pytest.raises(ValueError, match=str(SIZE)):  # the expected image size
        cpp.predict(_core.RgbdImage(rl, dl), _core.RgbdImage(rg, dg))
    bad_depth = dg.copy()
    bad_depth[3, 3] = np.nan
    with pytest.raises(ValueError, match="(?i)finite|nan"):
        cpp.predict(_core.RgbdImage(rg, dg), _core.RgbdImage(rg, bad_depth))
    with pytest.raises(ValueError, match="equal length"):
        cpp.predict_batch([_core.RgbdImage(rg, dg)], [])
    with pytest.raises(_core.ModelError, match="manifest"):
        _core.AlignmentModel.load(tmp_path / "missing")
    man = json.loads((out / C.MODEL_MANIFEST_NAME).read_text())
    man["kind"] = "vision"  # no such kind
    (tmp_path / C.MODEL_MANIFEST_NAME).write_text(json.dumps(man))
    (tmp_path / C.MODEL_ARTIFACT_NAME).write_bytes((out / C.MODEL_ARTIFACT_NAME).read_bytes())
    with pytest.raises(_core.ModelError, match="kind"):
        _core.AlignmentModel.load(tmp_path)
