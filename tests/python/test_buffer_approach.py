"""The demonstrations' approach (approach/: from the episode's start pose to b^W, twists,
gripper and the wrist frame before each step), in h5py and in C++, both ways; the segments of
load_frames, the approach's frame features, demos_per_object; files without it still read."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from buffer_helpers import core_buffer_class
from rarbot import constants as C
from rarbot.buffer import CorruptFileError, InvalidValueError, MemoryBuffer, ShapeError
from rarbot.testing.random_demos import assert_demos_equal, random_demonstration

HASH = "abcdefabcdef0123"


def with_approach(seed: int, steps: int = 4, approach: int = 3, **kw):
    d = random_demonstration(seed, num_steps=steps, frames=True, **kw)
    rng = np.random.default_rng(seed + 100)
    h, w = d.image_size
    d.approach_twist = rng.uniform(-0.1, 0.1, (approach, 6))
    d.approach_gripper = np.zeros(approach)
    d.approach_rgb = rng.integers(0, 256, (approach, h, w, 3), dtype=np.uint8)
    d.approach_depth = rng.uniform(0.2, 1.0, (approach, h, w)).astype(np.float32)
    return d


def test_approach_round_trips_both_ways_and_old_files_read(tmp_path):
    CoreBuffer = core_buffer_class()
    b = MemoryBuffer.create(tmp_path)
    d = with_approach(1)
    assert b.append(d, gzip_level=1) == "demo_00000"
    b.append(random_demonstration(2, num_steps=3, frames=True))  # frames, no approach
    b.append(random_demonstration(3))  # neither: every file before frames existed
    core = CoreBuffer.open(tmp_path)
    assert_demos_equal(d, core.load("demo_00000"))
    light = core.load("demo_00000", observations=False)
    assert light.approach_rgb is None and light.approach_twist.shape == (3, 6)
    assert not core.load("demo_00001").has_approach
    # C++ writes, h5py reads.
    core.append(core.load("demo_00000"))
    o = MemoryBuffer.open(tmp_path, verify=True)
    assert_demos_equal(d, o.load("demo_00003"))
    assert o.has_approach("demo_00003") and not o.has_approach("demo_00001")
    assert_demos_equal(o.load("demo_00003", observations=False), light, observations=False)


def test_load_frames_segments(tmp_path):
    b = MemoryBuffer.create(tmp_path)
    d = with_approach(4, steps=5, approach=2)
    b.append(d)
    b.append(random_demonstration(5, num_steps=3, frames=True))
    every = b.load_frames("demo_00000")  # "all": the approach, then the trajectory
    assert every.approach_steps == 2 and every.rgb.shape[0] == 7
    np.testing.assert_array_equal(every.rgb[:2], d.approach_rgb)
    np.testing.assert_array_equal(every.rgb[2:], d.traj_rgb)
    np.testing.assert_array_equal(every.twist[:2], d.approach_twist)
    np.testing.assert_array_equal(every.gripper[2:], d.traj_gripper)
    traj = b.load_frames("demo_00000", segment="trajectory")
    assert traj.approach_steps == 0
    np.testing.assert_array_equal(traj.depth, d.traj_depth)
    app = b.load_frames("demo_00000", segment="approach")
    np.testing.assert_array_equal(app.twist, d.approach_twist)
    assert b.load_frames("demo_00001").rgb.shape[0] == 3  # "all" of a demo without approach
    with pytest.raises(ShapeError, match="demo_00001.h5: approach/rgb: expected the approach"):
        b.load_frames("demo_00001", segment="approach")
    with pytest.raises(ValueError, match="segment"):
        b.load_frames("demo_00000", segment="bottleneck")


def test_bad_approach_is_refused_naming_the_field(tmp_path):
    b = MemoryBuffer.create(tmp_path)
    d = with_approach(6)
    d.approach_rgb = d.approach_rgb[:2]
    with pytest.raises(ShapeError, match=r"approach/rgb: expected shape \(3, 16, 16, 3\)"):
        b.append(d)
    d = with_approach(6)
    d.approach_gripper[1] = 2.0
    with pytest.raises(InvalidValueError, match=r"approach/gripper: expected values in \[0, 1\]"):
        b.append(d)
    d = with_approach(6)
    d.traj_rgb = d.traj_depth = None
    with pytest.raises(ShapeError, match="trajectory/rgb: expected the trajectory's frames"):
        b.append(d)
    b.append(with_approach(6))
    with h5py.File(tmp_path / "demo_00000.h5", "r+") as f:
        del f[C.APPROACH_DEPTH]
    for opener in (MemoryBuffer.open, core_buffer_class().open):
        with pytest.raises(CorruptFileError, match="approach/depth: expected a dataset of the"):
            opener(tmp_path)


def test_approach_frame_features_both_ways(tmp_path):
    CoreBuffer = core_buffer_class()
    b = MemoryBuffer.create(tmp_path)
    b.append(with_approach(7, steps=4, approach=3))
    b.append(random_demonstration(8, num_steps=2, frames=True))
    f0, a0 = np.ones((4, 5), np.float32), np.full((3, 5), 2, np.float32)
    b.write_frame_features("dino", HASH, {"demo_00000": f0}, approach={"demo_00000": a0})
    core = CoreBuffer.open(tmp_path)
    core.write_frame_features("dino", HASH, {"demo_00001": np.zeros((2, 5), np.float32)})
    for reader in (MemoryBuffer.open(tmp_path), CoreBuffer.open(tmp_path)):
        assert reader.read_frame_features("dino", HASH)["demo_00000"].tobytes() == f0.tobytes()
        assert list(reader.read_frame_features("dino", HASH, segment="approach")) == ["demo_00000"]
        every = reader.read_frame_features("dino", HASH, segment="all")
        np.testing.assert_array_equal(every["demo_00000"], np.concatenate([a0, f0]))
        assert every["demo_00001"].shape == (2, 5)
    for writer in (b, core):
        with pytest.raises(Exception, match="approach/rgb"):  # demo_00001 has no approach
            writer.write_frame_features(
                "dino",
                HASH,
                {"demo_00001": np.zeros((2, 5), np.float32)},
                approach={"demo_00001": np.zeros((1, 5), np.float32)},
            )
        with pytest.raises(Exception, match="demo_00000/approach"):  # A = 3
            writer.write_frame_features(
                "dino", HASH, {"demo_00000": f0}, approach={"demo_00000": a0[:2]}
            )


def test_demos_per_object_keeps_the_buffers_order(tmp_path):
    b = MemoryBuffer.create(tmp_path)
    for i, obj in enumerate(["a", "b", "a", "a", "b"]):
        d = random_demonstration(i)
        d.object_id = obj
        b.append(d)
    assert b.demos_per_object(1) == ["demo_00000", "demo_00001"]
    assert b.demos_per_object(2) == ["demo_00000", "demo_00001", "demo_00002", "demo_00004"]
    assert b.demos_per_object(0) == b.names()
    with pytest.raises(ValueError, match="demos_per_object"):
        b.demos_per_object(-1)


def test_extract_frame_features_covers_the_approach(tmp_path):
    """extract-features encodes the approach's frames into `approach` beside `frames`; a demo whose
    stored features lack its approach is encoded again, the others are not."""
    from rarbot.retrieval.features import extract_frame_features
    from rarbot.retrieval.registry import build_encoder

    b = MemoryBuffer.create(tmp_path)
    d = with_approach(9, steps=3, approach=2, height=48, width=48)
    b.append(d)
    enc = build_encoder("colour_shape")
    b.write_frame_features(  # extracted before approaches existed: trajectory rows only
        enc.name, enc.weights_hash, {"demo_00000": np.zeros((3, enc.dim), np.float32)}
    )
    assert extract_frame_features(b, enc, progress=False)
    app = b.read_frame_features(enc.name, enc.weights_hash, segment="approach")["demo_00000"]
    traj = b.read_frame_features(enc.name, enc.weights_hash)["demo_00000"]
    np.testing.assert_allclose(app, enc.encode(d.approach_rgb, d.approach_depth).numpy(), atol=1e-5)
    np.testing.assert_allclose(traj, enc.encode(d.traj_rgb, d.traj_depth).numpy(), atol=1e-5)
    core = core_buffer_class().open(tmp_path)  # the C++ reader (VINN's memory): the same rows
    every = core.read_frame_features(enc.name, enc.weights_hash, segment="all")["demo_00000"]
    np.testing.assert_array_equal(every, np.concatenate([app, traj]))
