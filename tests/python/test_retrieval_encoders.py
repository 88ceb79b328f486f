"""Encoder registry, the runtime contract of every encoder, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rarbot.retrieval import registry
from rarbot.retrieval.export import example_inputs
from rarbot.retrieval.registry import Encoder, UnknownEncoderError, build_encoder, register_encoder

ALL = [
    "dino_vits16",
    "dino_vits8",
    "dino_vitb16",
    "dinov2_vits14",
    "clip_vitb32",
    "r3m_rn50",
    "imagenet_rn50",
    "colour_shape",
    "contrastive_rgbd",
    "imagenet_effnet_lite0",
]


def test_available_lists_the_paper_encoders():
    assert set(ALL) <= set(registry.available_encoders())


def test_unknown_encoder_lists_available():
    with pytest.raises(UnknownEncoderError) as err:
        build_encoder("dino_vitz16")
    assert "dino_vitz16" in str(err.value) and "dino_vits16" in str(err.value)


@pytest.mark.parametrize("name", ALL)
def test_contract_shapes_and_normalisation(name):
    enc = build_encoder(name, tiny=True)
    rgb, depth = example_inputs(3)
    f = enc.encode(rgb, depth)
    assert f.dtype == torch.float32 and f.shape == (3, enc.dim)
    assert torch.allclose(f.norm(dim=1), torch.ones(3), atol=1e-5)
    # batch-independence: one image alone gives the same feature
    assert torch.allclose(enc.encode(rgb[:1], depth[:1]), f[:1], atol=1e-5)
    assert len(enc.weights_hash) == 64 and enc.name == name


def test_random_init_is_seeded_and_hashed():
    a, b = build_encoder("dino_vits16", tiny=True), build_encoder("dino_vits16", tiny=True)
    rgb, depth = example_inputs(2)
    assert torch.equal(a.encode(rgb, depth), b.encode(rgb, depth))
    c = build_encoder("dino_vits16", tiny=True, seed=1)
    assert c.weights_hash != a.weights_hash
    assert not torch.allclose(c.encode(rgb, depth), a.encode(rgb, depth))


def test_bad_images_are_refused():
    enc = build_encoder("colour_shape")
    rgb, depth = example_inputs(2)
    with pytest.raises(ValueError, match="rgb: expected uint8"):
        enc.encode(rgb.float(), depth)
    with pytest.raises(ValueError, match="depth: expected float32"):
        enc.encode(rgb, depth[:1])


def test_register_a_new_encoder_by_name():
    class Mean(torch.nn.Module):
        def forward(self, rgb, depth):
            return torch.cat([rgb.float().mean(dim=(1, 2)), depth.mean(dim=(1, 2))[:, None]], 1)

    @register_encoder("test_mean_colour", needs_weights=False)
    def _build(weights=None, tiny=False):
        return Encoder(Mean(), "test_mean_colour", "", 4)

    try:
        assert "test_mean_colour" in registry.available_encoders()
        enc = build_encoder("test_mean_colour")
        assert enc.encode(*example_inputs(2)).shape == (2, 4)
        with pytest.raises(ValueError, match="registered twice"):
            register_encoder("test_mean_colour")(_build)
    finally:
        registry._REGISTRY.pop("test_mean_colour")


def test_preprocessing_resolutions_and_normalisation():
    from rarbot.retrieval.preprocessing import OPENAI_CLIP_MEAN

    assert build_encoder("dino_vits16", tiny=True).features.preprocess.size == 128
    assert build_encoder("dinov2_vits14", tiny=True).features.preprocess.size == 224
    clip = build_encoder("clip_vitb32", tiny=True).features.preprocess
    assert clip.size == 224 and clip.interpolation == "bicubic"
    grey = torch.full((1, 128, 128, 3), 255, dtype=torch.uint8)
    x = clip(grey)
    want = (1.0 - torch.tensor(OPENAI_CLIP_MEAN)) / torch.tensor(
        [0.26862954, 0.26130258, 0.27577711]
    )
    assert torch.allclose(x[0, :, 100, 100], want, atol=1e-5)


def test_colour_shape_sees_colour_and_height():
    enc = build_encoder("colour_shape")
    rgb = np.full((4, 64, 64, 3), 120, np.uint8)
    depth = np.full((4, 64, 64), 0.5, np.float32)
    depth[:, 20:40, 20:40] = 0.39  # an 11 cm object
    rgb[:, 20:40, 20:40] = (200, 30, 30)
    rgb[2:, 20:40, 20:40] = (30, 30, 200)  # other colour
    depth[1, 20:40, 20:40] = depth[3, 20:40, 20:40] = 0.45  # 5 cm
    f = enc.encode(rgb, depth)
    same = float(f[0] @ enc.encode(rgb[:1], depth[:1])[0])
    other_height, other_colour, other_both = (
        float(f[0] @ f[1]),
        float(f[0] @ f[2]),
        float(f[0] @ f[3]),
    )
    assert same == pytest.approx(1.0)
    assert other_both < min(other_height, other_colour) and max(other_height, other_colour) < 0.9
