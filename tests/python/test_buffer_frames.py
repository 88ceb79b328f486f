"""The demonstrations' frames (trajectory/rgb, trajectory/depth: the wrist observation before each
step, what the baselines BC and VINN learn from) and their features, in h5py and in C++, both
ways; files written without frames still read."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from buffer_helpers import core_buffer_class, make_buffer
from rarbot import constants as C
from rarbot.buffer import (
    BufferNotFoundError,
    CorruptFileError,
    InvalidValueError,
    MemoryBuffer,
    ShapeError,
)
from rarbot.testing.random_demos import assert_demos_equal, random_demonstration

HASH = "abcdefabcdef0123"


@pytest.fixture
def CoreBuffer():
    return core_buffer_class()


def test_frames_round_trip_and_stay_optional(tmp_path):
    b = MemoryBuffer.create(tmp_path)
    with_frames = random_demonstration(1, num_steps=5, frames=True)
    assert with_frames.traj_rgb.shape == (5, 16, 16, 3) and with_frames.has_frames
    b.append(with_frames, gzip_level=2)
    b.append(random_demonstration(2))  # the layout of every file before frames existed
    o = MemoryBuffer.open(tmp_path, verify=True)
    assert_demos_equal(with_frames, o.load("demo_00000"))
    assert not o.load("demo_00001").has_frames
    assert not o.load("demo_00000", observations=False).has_frames
    frames = o.load_frames("demo_00000")
    np.testing.assert_array_equal(frames.rgb, with_frames.traj_rgb)
    np.testing.assert_array_equal(frames.twist, with_frames.traj_twist)
    assert frames.dt == with_frames.dt
    with pytest.raises(ShapeError, match="demo_00001.h5: trajectory/rgb: expected the wrist"):
        o.load_frames("demo_00001")


def test_bad_frames_are_refused_naming_the_field(tmp_path):
    b = MemoryBuffer.create(tmp_path)
    d = random_demonstration(3, num_steps=4, frames=True)
    d.traj_rgb = d.traj_rgb[:3]
    with pytest.raises(ShapeError, match=r"trajectory/rgb: expected shape \(4, 16, 16, 3\)"):
        b.append(d)
    d = random_demonstration(3, num_steps=4, frames=True)
    d.traj_depth[2, 1, 1] = np.inf
    with pytest.raises(InvalidValueError, match="trajectory/depth: expected finite values"):
        b.append(d)
    b.append(random_demonstration(3, num_steps=4, frames=True))
    with h5py.File(tmp_path / "demo_00000.h5", "r+") as f:
        del f[C.TRAJ_DEPTH]
    with pytest.raises(CorruptFileError, match="trajectory/depth: expected a dataset beside"):
        MemoryBuffer.open(tmp_path)


def test_frames_cross_languages_both_ways(tmp_path, CoreBuffer):
    MemoryBuffer.create(tmp_path / "py").append(random_demonstration(4, frames=True), gzip_level=3)
    core = CoreBuffer.open(tmp_path / "py", verify_checksums=True)
    assert_demos_equal(random_demonstration(4, frames=True), core.load("demo_00000"))
    assert core.load("demo_00000", observations=False).traj_rgb is None

    cc = CoreBuffer.create(tmp_path / "cc")
    cc.append(random_demonstration(5, height=12, width=20, num_steps=7, frames=True))
    cc.append(random_demonstration(6))  # no frames: written without the datasets
    py = MemoryBuffer.open(tmp_path / "cc", verify=True)
    assert_demos_equal(
        random_demonstration(5, height=12, width=20, num_steps=7, frames=True),
        py.load("demo_00000"),
    )
    assert not py.load("demo_00001").has_frames
    with h5py.File(tmp_path / "cc" / "demo_00001.h5") as f:
        assert C.TRAJ_RGB not in f and C.TRAJ_DEPTH not in f
    bad = random_demonstration(7, frames=True)
    bad.traj_depth = bad.traj_depth.astype(np.float64)
    with pytest.raises(ShapeError, match="trajectory/depth: expected dtype float32"):
        cc.append(bad)


def test_frame_features_both_ways(tmp_path, CoreBuffer):
    b = MemoryBuffer.create(tmp_path)
    for i, steps in enumerate((3, 5, 4)):
        b.append(random_demonstration(i, num_steps=steps, frames=i != 1))
    rng = np.random.default_rng(0)
    f0 = rng.normal(size=(3, 6)).astype(np.float32)
    f2 = rng.normal(size=(4, 6)).astype(np.float32)
    assert b.write_frame_features("dino", HASH, {"demo_00000": f0}) == "dino@abcdefabcdef"
    core = CoreBuffer.open(tmp_path)
    core.write_frame_features("dino", HASH, {"demo_00002": f2})  # C++ merges the h5py file
    for reader in (MemoryBuffer.open(tmp_path), CoreBuffer.open(tmp_path)):
        got = reader.read_frame_features("dino", HASH)
        assert list(got) == ["demo_00000", "demo_00002"]
        assert got["demo_00000"].tobytes() == f0.tobytes()
        assert got["demo_00002"].tobytes() == f2.tobytes()
        assert reader.frame_feature_keys() == ["dino@abcdefabcdef"]
        assert reader.feature_keys() == []  # observation features are another set
    for writer in (b, core):
        with pytest.raises(InvalidValueError, match="demo_00001.h5: trajectory/rgb"):
            writer.write_frame_features("dino", HASH, {"demo_00001": f0})
        with pytest.raises(ShapeError, match="demo_00000/frames"):
            writer.write_frame_features("dino", HASH, {"demo_00000": f2})
        with pytest.raises(BufferNotFoundError, match="dino@abcdefabcdef"):
            writer.read_frame_features("clip", HASH)


def test_replace_drops_the_old_demos_frame_features(tmp_path, CoreBuffer):
    make_buffer(tmp_path, n=2, frames=True)
    b = MemoryBuffer.open(tmp_path)
    b.write_frame_features("dino", HASH, {"demo_00000": np.ones((6, 3), np.float32)})
    core = CoreBuffer.open(tmp_path)
    core.replace("demo_00000", random_demonstration(9, frames=True))
    assert MemoryBuffer.open(tmp_path).read_frame_features("dino", HASH) == {}


def test_extract_features_stores_the_frames_features_too(tmp_path, capsys):
    """extract-features encodes every frame of the demos recorded with frames (VINN's memory),
    skips the others, and a second run encodes only the demos appended since."""
    from rarbot.cli import main as cli_main
    from rarbot.retrieval.features import extract_frame_features
    from rarbot.retrieval.registry import build_encoder

    b = MemoryBuffer.create(tmp_path)
    b.append(random_demonstration(0, height=48, width=48, num_steps=5, frames=True))
    b.append(random_demonstration(1, height=48, width=48))  # collected before frames existed
    assert (
        cli_main(["extract-features", "--buffer", str(tmp_path), "--encoder", "colour_shape"]) == 0
    )
    out = capsys.readouterr().out
    enc = build_encoder("colour_shape")
    assert f"frame features {enc.name}@" in out
    feats = MemoryBuffer.open(tmp_path).read_frame_features(enc.name, enc.weights_hash)
    assert list(feats) == ["demo_00000"]
    frames = b.load_frames("demo_00000")
    np.testing.assert_allclose(
        feats["demo_00000"], enc.encode(frames.rgb, frames.depth).numpy(), atol=1e-6
    )
    b.append(random_demonstration(2, height=48, width=48, num_steps=3, frames=True))
    assert extract_frame_features(b, enc, progress=False) == feature_key_of(enc)
    feats2 = b.read_frame_features(enc.name, enc.weights_hash)
    assert list(feats2) == ["demo_00000", "demo_00002"] and feats2["demo_00002"].shape[0] == 3
    assert feats2["demo_00000"].tobytes() == feats["demo_00000"].tobytes()
    old = MemoryBuffer.create(tmp_path / "old")
    old.append(random_demonstration(3, height=48, width=48))
    assert extract_frame_features(old, enc, progress=False) is None


def feature_key_of(enc) -> str:
    from rarbot.buffer import feature_key

    return feature_key(enc.name, enc.weights_hash)
