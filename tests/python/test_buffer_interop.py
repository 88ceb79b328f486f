"""C++ (rarbot._core.MemoryBuffer, libhdf5 1.10) and h5py (rarbot.buffer) read each other's files."""

from __future__ import annotations

import numpy as np
import pytest

from buffer_helpers import core_buffer_class, flip_bytes, make_buffer
from rarbot import constants as C
from rarbot.buffer import (
    BufferError,
    BufferIOError,
    BufferNotFoundError,
    CorruptFileError,
    InvalidValueError,
    MemoryBuffer,
    SchemaVersionError,
    ShapeError,
)
from rarbot.testing.random_demos import assert_demos_equal, random_demonstration


@pytest.fixture
def CoreBuffer():
    return core_buffer_class()


def test_python_written_read_by_cpp(tmp_path, CoreBuffer):
    make_buffer(tmp_path, n=2, num_observations=5)
    MemoryBuffer.open(tmp_path).append(random_demonstration(2, num_observations=5), gzip_level=3)
    core = CoreBuffer.open(tmp_path, verify_checksums=True)
    assert core.names() == ["demo_00000", "demo_00001", "demo_00002"] and len(core) == 3
    py_entries = [e.to_json() for e in MemoryBuffer.open(tmp_path).entries]
    assert core.entries == py_entries
    for i, name in enumerate(core.names()):
        assert_demos_equal(random_demonstration(i, num_observations=5), core.load(name))
    lazy = core.load("demo_00001", observations=False)
    assert lazy.obs_rgb.shape == (0, 16, 16, 3)
    assert_demos_equal(random_demonstration(1, num_observations=5), lazy, observations=False)


def test_cpp_written_read_by_python(tmp_path, CoreBuffer):
    core = CoreBuffer.create(tmp_path)
    demos = [
        random_demonstration(i, height=12, width=20, num_observations=3, num_steps=9)
        for i in range(3)
    ]
    assert [core.append(d, gzip_level=2 * i, checksum=i != 1) for i, d in enumerate(demos)] == [
        "demo_00000",
        "demo_00001",
        "demo_00002",
    ]
    b = MemoryBuffer.open(tmp_path, verify=True)
    assert b.names() == core.names()
    for d, name in zip(demos, b.names(), strict=True):
        assert_demos_equal(d, b.load(name))
        assert_demos_equal(d, core.load(name))
    # appends interleave across languages under the shared lock and name sequence
    assert b.append(random_demonstration(5)) == "demo_00003"
    assert core.append(random_demonstration(6)) == "demo_00004"
    assert CoreBuffer.open(tmp_path).names() == MemoryBuffer.open(tmp_path).names()


def test_features_both_ways(tmp_path, CoreBuffer):
    make_buffer(tmp_path, n=3, num_observations=4)
    rng = np.random.default_rng(1)
    feats = {
        f"demo_0000{i}": (
            rng.normal(size=(4, 6)).astype(np.float32),
            rng.normal(size=6).astype(np.float32),
        )
        for i in range(3)
    }
    h = "abcdefabcdef0123"
    MemoryBuffer.open(tmp_path).write_features("dino", h, {"demo_00000": feats["demo_00000"]})
    core = CoreBuffer.open(tmp_path)
    core.write_features("dino", h, {"demo_00002": feats["demo_00002"]})  # C++ merges the h5py file
    core.write_features("clip", h, {"demo_00001": feats["demo_00001"]})
    py = MemoryBuffer.open(tmp_path).read_features("dino", h)
    cc = core.read_features("dino", h)
    assert sorted(py) == sorted(cc) == ["demo_00000", "demo_00002"]
    for n in py:
        for a, b, c in zip(py[n], cc[n], feats[n], strict=True):
            assert a.tobytes() == b.tobytes() == c.tobytes()
    m = core.read_feature_matrix("dino", h)
    assert m["demo_names"] == ["demo_00000", "demo_00002"]
    assert m["obs"].shape == (8, 6) and m["obs"].dtype == np.float32
    np.testing.assert_array_equal(m["row_demo"], [0, 0, 0, 0, 1, 1, 1, 1])
    np.testing.assert_array_equal(m["row_obs"], [0, 1, 2, 3, 0, 1, 2, 3])
    np.testing.assert_array_equal(m["bottleneck"][1], feats["demo_00002"][1])
    assert (
        core.feature_keys()
        == MemoryBuffer.open(tmp_path).feature_keys()
        == ["clip@abcdefabcdef", "dino@abcdefabcdef"]
    )
    with pytest.raises(BufferNotFoundError, match="clip@abcdefabcdef, dino@abcdefabcdef"):
        core.read_features("siglip", h)


# 2^40 rows lie far beyond the file; (2^62 + 1) x 4 floats also wraps 2^64 (to 4 values) in a
# size computed without a check. Declared, never written: the file stays a few kB.
@pytest.mark.parametrize("rows", [2**40, 2**62 + 1])
def test_feature_rows_beyond_the_file_are_corrupt_for_both(tmp_path, CoreBuffer, rows):
    import h5py

    from rarbot.buffer.features import feature_path

    make_buffer(tmp_path, n=2, num_observations=4)
    rng = np.random.default_rng(2)
    feats = {
        f"demo_0000{i}": (
            rng.normal(size=(4, 4)).astype(np.float32),
            rng.normal(size=4).astype(np.float32),
        )
        for i in range(2)
    }
    h = "abcdefabcdef0123"
    MemoryBuffer.open(tmp_path).write_features("dino", h, feats)
    with h5py.File(feature_path(tmp_path, "dino", h), "r+") as f:
        del f["demo_00001"][C.FEAT_OBS]
        f["demo_00001"].create_dataset(C.FEAT_OBS, shape=(rows, 4), dtype="f4", chunks=(1, 4))
    for reader in (MemoryBuffer.open(tmp_path), CoreBuffer.open(tmp_path)):
        with pytest.raises(
            CorruptFileError,
            match=rf"demo_00001/obs: expected a row count consistent with the file size "
            rf"\(\d+ bytes, 16 per row\), got {rows} rows",
        ):
            reader.read_features("dino", h)


def test_cpp_errors_are_the_python_classes(tmp_path, CoreBuffer):
    make_buffer(tmp_path, n=2)
    core = CoreBuffer.open(tmp_path)
    bad = random_demonstration(0)
    bad.obs_label[1, 3] = np.nan
    with pytest.raises(InvalidValueError) as info:
        core.append(bad)
    assert isinstance(info.value, ValueError) and info.value.field == C.OBS_LABEL
    wrong = random_demonstration(0)
    wrong.obs_depth = wrong.obs_depth.astype(np.float64)
    with pytest.raises(ShapeError, match="observations/depth: expected dtype float32, got float64"):
        core.append(wrong)
    wrong = random_demonstration(0)
    wrong.obs_rgb = wrong.obs_rgb[:, :8]
    with pytest.raises(ShapeError, match=r"observations/rgb: expected shape \(4, 16, 16, 3\)"):
        core.append(wrong)
    with pytest.raises(BufferNotFoundError):
        core.load("demo_00099")
    with pytest.raises(BufferNotFoundError):
        CoreBuffer.open(tmp_path / "nowhere")
    (tmp_path / "file").write_text("x")
    with pytest.raises(BufferIOError) as io:
        CoreBuffer.create(tmp_path / "file")
    assert isinstance(io.value, OSError)
    flip_bytes(tmp_path / "demo_00001.h5", [(tmp_path / "demo_00001.h5").stat().st_size // 2])
    with pytest.raises(CorruptFileError) as corrupt:
        CoreBuffer.open(tmp_path).load("demo_00001")
    assert corrupt.value.path == str(tmp_path / "demo_00001.h5")
    assert corrupt.value.field.startswith(C.OBS)
    assert len(CoreBuffer.open(tmp_path, skip_invalid=True, verify_checksums=True).invalid) == 1


def test_cpp_rejects_unknown_schema_and_truncation(tmp_path, CoreBuffer):
    import h5py

    make_buffer(tmp_path, n=2)
    with h5py.File(tmp_path / "demo_00000.h5", "r+") as f:
        f.attrs[C.ATTR_SCHEMA_VERSION] = np.int64(3)
    p = tmp_path / "demo_00001.h5"
    p.write_bytes(p.read_bytes()[:1000])
    with pytest.raises(
        SchemaVersionError, match="demo_00000.h5: @schema_version: expected 1, got 3"
    ):
        CoreBuffer.open(tmp_path)
    core = CoreBuffer.open(tmp_path, skip_invalid=True)
    assert len(core) == 0 and [f for f, _ in core.invalid] == ["demo_00000.h5", "demo_00001.h5"]
    assert issubclass(SchemaVersionError, BufferError)
