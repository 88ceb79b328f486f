"""FeatureIndex: argmax over every stored observation, top-k, aggregation, mismatch errors."""

from __future__ import annotations

import numpy as np
import pytest

from rarbot.retrieval.index import FeatureIndex, FeatureMismatchError

H = "a" * 64


def _feats():
    e = np.eye(4, dtype=np.float32)
    return {
        "demo_00000": (np.stack([e[0], e[1]]), e[2]),
        "demo_00001": (np.stack([e[3], 0.6 * e[0] + 0.8 * e[3]]), e[1]),
    }


def test_argmax_over_all_observations_and_bottlenecks():
    idx = FeatureIndex("enc", H, _feats())
    assert len(idx) == 6
    hit = idx.retrieve(np.array([0.0, 0.0, 0.0, 1.0]), "enc", H)[0]
    assert (hit.demo, hit.obs_index) == ("demo_00001", 0) and hit.score == pytest.approx(1.0)
    hit = idx.retrieve(np.array([0.0, 0.0, 5.0, 0.0]), "enc", H)[0]  # unnormalised query
    assert (hit.demo, hit.obs_index, hit.score) == ("demo_00000", -1, pytest.approx(1.0))
    no_b = FeatureIndex("enc", H, _feats(), include_bottlenecks=False)
    assert len(no_b) == 4 and no_b.retrieve(np.array([0, 0, 1.0, 0]), "enc", H)[
        0
    ].score == pytest.approx(0.0)


def test_topk_and_aggregation():
    idx = FeatureIndex("enc", H, _feats(), include_bottlenecks=False)
    q = np.array([[1.0, 0.0, 0.0, 0.1]])
    top = idx.topk(q, "enc", H, k=3)[0]
    assert [(h.demo, h.obs_index) for h in top] == [
        ("demo_00000", 0),
        ("demo_00001", 1),
        ("demo_00001", 0),
    ]
    assert all(a.score >= b.score for a, b in zip(top, top[1:], strict=False))
    best = idx.topk(q, "enc", H, k=2, aggregate="max")[0]
    assert [h.demo for h in best] == ["demo_00000", "demo_00001"]
    mean = idx.topk(q, "enc", H, k=2, aggregate="mean")[0]
    qn = q[0] / np.linalg.norm(q[0])
    want = {
        "demo_00000": (qn @ [1, 0, 0, 0] + qn @ [0, 1, 0, 0]) / 2,
        "demo_00001": (qn @ [0, 0, 0, 1] + qn @ [0.6, 0, 0, 0.8]) / 2,
    }
    assert {h.demo: h.score for h in mean} == pytest.approx(want)
    assert [h.demo for h in mean] == sorted(want, key=want.get, reverse=True)
    assert mean[1].obs_index == 1  # the best-matching row of the demonstration
    with pytest.raises(ValueError, match="aggregate"):
        idx.topk(q, "enc", H, aggregate="median")


def test_features_of_another_encoder_or_hash_are_refused():
    idx = FeatureIndex("dino_vits16", H, _feats())
    q = np.ones(4, np.float32)
    with pytest.raises(FeatureMismatchError, match="clip_vitb32.*dino_vits16"):
        idx.retrieve(q, "clip_vitb32", H)
    with pytest.raises(FeatureMismatchError, match="weights bbbbbbbbbbbb"):
        idx.retrieve(q, "dino_vits16", "b" * 64)
    with pytest.raises(FeatureMismatchError, match="dim 3"):
        idx.retrieve(np.ones(3), "dino_vits16", H)
