"""Feature extraction into a real buffer, retrieval accuracy, the eval-retrieval CLI."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from rarbot.buffer import BufferNotFoundError
from rarbot.cli import main as cli_main
from rarbot.retrieval.evaluate import (
    QueryResult,
    accuracy,
    confusion,
    evaluate_encoder,
    task_accuracy,
    wilson_interval,
)
from rarbot.retrieval.features import extract_features
from rarbot.retrieval.index import FeatureIndex, FeatureMismatchError
from rarbot.retrieval.registry import build_encoder
from rarbot.testing.retrieval_scenes import (
    CLASSES,
    ObjectClass,
    make_retrieval_buffer,
    make_retrieval_pair,
)


@pytest.fixture(scope="module")
def buffers(tmp_path_factory):
    root = tmp_path_factory.mktemp("retrieval")
    memory, queries = make_retrieval_pair(
        root, train_instances=2, query_instances=2, size=48, num_observations=4
    )
    return root, memory, queries


def test_wilson_interval():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-3) and hi == pytest.approx(0.9433, abs=1e-3)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.7225, abs=1e-3)


def test_extract_features_stores_obs_and_bottleneck(buffers):
    _, memory, _ = buffers
    enc = build_encoder("colour_shape")
    key = extract_features(memory, enc, progress=False)
    assert key in memory.feature_keys()
    feats = memory.read_features(enc.name, enc.weights_hash)
    assert set(feats) == set(memory.names())
    demo = memory.load(memory.names()[0])
    obs, bott = feats[memory.names()[0]]
    assert obs.shape == (4, enc.dim) and bott.shape == (enc.dim,)
    np.testing.assert_allclose(obs, enc.encode(demo.obs_rgb, demo.obs_depth).numpy(), atol=1e-6)
    np.testing.assert_allclose(
        bott,
        enc.encode(demo.bottleneck_rgb[None], demo.bottleneck_depth[None])[0].numpy(),
        atol=1e-6,
    )


def test_extract_features_adds_the_demos_appended_since(tmp_path):
    """A second extraction encodes only the demos the feature file lacks and leaves the rows
    already stored as they were (the runtime refuses demos without features)."""
    memory, _ = make_retrieval_pair(
        tmp_path, train_instances=1, query_instances=1, size=48, num_observations=4
    )
    enc = build_encoder("colour_shape")
    extract_features(memory, enc, progress=False)
    before = memory.read_features(enc.name, enc.weights_hash)
    added = memory.append(memory.load(memory.names()[0]))
    calls = []
    encode = enc.encode
    enc.encode = lambda rgb, depth: calls.append(len(rgb)) or encode(rgb, depth)
    extract_features(memory, enc, progress=False)
    after = memory.read_features(enc.name, enc.weights_hash)
    assert set(after) == set(memory.names()) == set(before) | {added}
    assert sum(calls) == 4 + 1  # the new demo's observations and its bottleneck, nothing more
    for name, (obs, bott) in before.items():
        assert after[name][0].tobytes() == obs.tobytes()
        assert after[name][1].tobytes() == bott.tobytes()
    np.testing.assert_array_equal(after[added][0], before[memory.names()[0]][0])
    calls.clear()
    extract_features(memory, enc, progress=False)  # nothing missing: nothing encoded
    assert calls == []


def test_index_refuses_features_of_another_encoder(buffers):
    _, memory, _ = buffers
    enc = build_encoder("colour_shape")
    extract_features(memory, enc, progress=False)
    index = FeatureIndex.from_buffer(memory, enc.name, enc.weights_hash)
    other = build_encoder("contrastive_rgbd", tiny=True)
    q = other.encode(
        *map(
            lambda a: a[None],
            (
                memory.load(memory.names()[0]).bottleneck_rgb,
                memory.load(memory.names()[0]).bottleneck_depth,
            ),
        )
    )
    with pytest.raises(FeatureMismatchError):
        index.retrieve(q.numpy(), other.name, other.weights_hash)
    with pytest.raises(BufferNotFoundError):  # never extracted for this encoder + hash
        FeatureIndex.from_buffer(memory, other.name, other.weights_hash)


def test_colour_shape_beats_chance_on_unseen_objects(buffers):
    _, memory, queries = buffers
    results = evaluate_encoder(build_encoder("colour_shape"), memory, queries, progress=False)
    assert len(results) == len(queries.names()) * 4
    (acc,) = accuracy(results, {c.name for c in CLASSES})
    assert acc.split == "intra" and acc.n == len(results)
    assert acc.accuracy > 0.6  # chance is 1 / 5
    assert acc.ci_low <= acc.accuracy <= acc.ci_high
    table = confusion(results)
    assert sum(sum(c.values()) for c in table.values()) == len(results)


def test_inter_class_queries_give_a_confusion_table(buffers, tmp_path):
    _, memory, _ = buffers
    inter = make_retrieval_buffer(
        tmp_path / "inter",
        "inter",
        range(200, 201),
        size=48,
        num_observations=3,
        classes=[ObjectClass("banana", "bar", 0.15, 0.04, 0.4)],
    )
    results = evaluate_encoder(build_encoder("colour_shape"), memory, inter, progress=False)
    assert accuracy(results, {c.name for c in CLASSES}) == []  # no banana in the memory
    assert set(confusion(results)) == {"banana"}


@pytest.mark.slow
def test_eval_retrieval_cli_writes_csv_and_pngs(buffers, tmp_path, capsys):
    root, _, _ = buffers
    out = tmp_path / "eval"
    rc = cli_main(
        [
            "eval-retrieval",
            "--buffer",
            str(root / "memory"),
            "--queries",
            str(root / "queries"),
            "--encoders",
            "colour_shape,contrastive_rgbd",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    rows = list(csv.DictReader(open(out / "retrieval_accuracy.csv")))
    assert [r["encoder"] for r in rows] == ["colour_shape", "contrastive_rgbd"]
    for name in ("retrieval_accuracy.png", "retrieval_gallery.png", "queries.csv", "confusion.csv"):
        assert (out / name).stat().st_size > 0
    assert (out / "retrieval_accuracy.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "colour_shape" in capsys.readouterr().out


def test_extract_features_cli_unknown_encoder(buffers):
    root, _, _ = buffers
    from rarbot.retrieval.registry import UnknownEncoderError

    with pytest.raises(UnknownEncoderError, match="available: .*dino_vits16"):
        cli_main(["extract-features", "--buffer", str(root / "memory"), "--encoder", "nope"])


def test_bar_chart_with_perfect_and_zero_accuracy(tmp_path):
    from rarbot.retrieval.evaluate import Accuracy, plot_accuracy

    accs = []
    for name, k in (("perfect", 7), ("none", 0)):
        lo, hi = wilson_interval(k, 7)
        accs.append(Accuracy(name, "intra", 7, k, k / 7, lo, hi, 2, k / 7, k / 7))
    plot_accuracy(tmp_path / "a.png", accs)
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"


def test_cached_and_uncached_evaluation_agree(buffers):
    _, memory, queries = buffers
    enc = build_encoder("colour_shape")
    cached = evaluate_encoder(enc, memory, queries, progress=False)
    assert any(k.startswith("colour_shape@") for k in queries.feature_keys())
    fresh = evaluate_encoder(enc, memory, queries, progress=False, cache=False)
    assert [(r.query_demo, r.retrieved_demo, r.retrieved_obs) for r in cached] == [
        (r.query_demo, r.retrieved_demo, r.retrieved_obs) for r in fresh
    ]
    assert [r.score for r in cached] == pytest.approx([r.score for r in fresh], abs=1e-6)


def test_inter_class_queries_are_scored_by_task():
    # A banana has no demonstration of its class; retrieving a grasp demonstration (of any
    # class) is the useful answer, a pour demonstration is not.
    def q(i, retrieved_class, retrieved_task):
        return QueryResult(
            "enc", "q", "banana_inter_0", "banana", "inter", i, "d", "o",
            retrieved_class, 0, 0.9, "grasp", retrieved_task,
        )  # fmt: skip

    rs = [q(0, "bottle", "grasp"), q(1, "mug", "pour"), q(2, "can", "grasp"), q(3, "can", "grasp")]
    assert accuracy(rs, {"bottle", "mug", "can"}) == []
    (acc,) = task_accuracy(rs, {"bottle", "mug", "can"})
    assert (acc.criterion, acc.split, acc.n, acc.correct) == ("task", "inter", 4, 3)
    assert acc.ci_low < 0.75 < acc.ci_high
