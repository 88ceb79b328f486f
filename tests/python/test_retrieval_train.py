"""Self-supervised contrastive training on a buffer's own observations (rarbot train-encoder)."""

from __future__ import annotations

import pytest
import torch

from rarbot.cli import main as cli_main
from rarbot.retrieval.encoders.contrastive import CnnConfig, load_checkpoint
from rarbot.retrieval.registry import build_encoder
from rarbot.retrieval.train import TrainConfig, train_contrastive
from rarbot.testing.retrieval_scenes import make_retrieval_buffer
from rarbot.weights.registry import WeightsError


@pytest.fixture(scope="module")
def buffer(tmp_path_factory):
    return make_retrieval_buffer(
        tmp_path_factory.mktemp("train") / "b", "train", range(2), size=32, num_observations=4
    )


def test_training_lowers_the_infonce_loss_and_loads(buffer, tmp_path):
    path = train_contrastive(
        buffer,
        tmp_path / "enc",
        TrainConfig(steps=60, demos_per_batch=8, lr=3e-3),
        CnnConfig(widths=(8, 16), dim=16, input_size=32),
        progress=False,
    )
    ckpt = torch.load(path, weights_only=True)
    assert ckpt["meta"]["loss_last"] < ckpt["meta"]["loss_first"]
    net, cfg = load_checkpoint(tmp_path / "enc")  # a directory works too
    assert cfg.dim == 16
    enc = build_encoder("contrastive_rgbd", weights=tmp_path / "enc")
    demo = buffer.load(buffer.names()[0])
    f = enc.encode(demo.obs_rgb, demo.obs_depth)
    assert f.shape == (4, 16) and enc.weights_hash != build_encoder("contrastive_rgbd").weights_hash


def test_bad_checkpoint(tmp_path):
    torch.save({"format": "something else"}, tmp_path / "encoder.pt")
    with pytest.raises(WeightsError, match="field 'format'"):
        build_encoder("contrastive_rgbd", weights=tmp_path / "encoder.pt")


def test_too_few_demos(tmp_path, buffer):
    with pytest.raises(ValueError, match="at least 2 demonstrations"):
        train_contrastive(buffer, tmp_path, TrainConfig(steps=1, split="intra"), progress=False)


@pytest.mark.slow
def test_train_encoder_cli_exports(buffer, tmp_path):
    out = tmp_path / "enc_contrastive"
    assert (
        cli_main(
            [
                "train-encoder",
                "--buffer",
                str(buffer.path),
                "--out",
                str(out),
                "--steps",
                "3",
                "--demos-per-batch",
                "4",
            ]
        )
        == 0
    )
    for f in ("encoder.pt", "model.ts", "manifest.json"):
        assert (out / f).is_file()
