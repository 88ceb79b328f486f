"""rarbot.buffer (h5py side): round trips, validation, damaged files, skip_invalid, features."""

from __future__ import annotations

import json
import multiprocessing as mp
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from buffer_helpers import flip_bytes, make_buffer
from rarbot import constants as C
from rarbot.buffer import (
    BufferError,
    BufferExistsError,
    BufferIOError,
    BufferNotFoundError,
    CorruptFileError,
    InvalidValueError,
    MemoryBuffer,
    SchemaVersionError,
    ShapeError,
    read_demo_file,
)
from rarbot.testing.random_demos import assert_demos_equal, random_demonstration


def test_round_trip_bit_exact(tmp_path):
    b = MemoryBuffer.create(tmp_path / "buf")
    names = [b.append(random_demonstration(i, num_observations=3 + i)) for i in range(3)]
    names.append(b.append(random_demonstration(9), gzip_level=4))
    assert names == ["demo_00000", "demo_00001", "demo_00002", "demo_00003"]
    o = MemoryBuffer.open(tmp_path / "buf", verify=True)
    assert o.names() == names and len(o) == 4 and "demo_00001" in o
    assert [e.num_observations for e in o.entries] == [3, 4, 5, 4]
    assert o.entries[0].image_size == (16, 16)
    for i, name in zip([0, 1, 2, 9], names, strict=True):
        assert_demos_equal(
            random_demonstration(i, num_observations=3 + i if i < 9 else 4), o.load(name)
        )
    lazy = o.load("demo_00002", observations=False)
    assert lazy.obs_rgb.shape == (0, 16, 16, 3) and lazy.num_observations == 0
    assert_demos_equal(random_demonstration(2, num_observations=5), lazy, observations=False)
    assert o.verify() == [] and o.ignored == [] and o.invalid == []


def test_iter_observations_batches(tmp_path):
    b = make_buffer(tmp_path, n=1, num_observations=7)
    demo = b.load("demo_00000")
    batches = list(b.iter_observations("demo_00000", batch=3))
    assert [x.start for x in batches] == [0, 3, 6]
    np.testing.assert_array_equal(np.concatenate([x.rgb for x in batches]), demo.obs_rgb)
    np.testing.assert_array_equal(np.concatenate([x.label for x in batches]), demo.obs_label)
    with pytest.raises(BufferNotFoundError, match="demo_00042"):
        b.load("demo_00042")


def test_file_layout_follows_the_schema(tmp_path):
    make_buffer(tmp_path, n=1, num_observations=5, num_steps=9)
    with h5py.File(tmp_path / "demo_00000.h5", "r") as f:
        assert f.attrs[C.ATTR_FORMAT] == C.DEMO_FORMAT
        assert f.attrs[C.ATTR_SCHEMA_VERSION] == C.BUFFER_SCHEMA_VERSION
        assert json.loads(f.attrs[C.ATTR_ATTRIBUTES_JSON])["note"] == "synthetic"
        assert f[C.OBS_RGB].shape == (5, 16, 16, 3) and f[C.OBS_RGB].dtype == np.uint8
        assert f[C.OBS_RGB].chunks == (1, 16, 16, 3) and f[C.OBS_RGB].fletcher32
        assert f[C.OBS_RGB].compression is None  # gzip is opt-in
        assert f[C.OBS_DEPTH].dtype == np.float32 and f[C.OBS_LABEL].dtype == np.float64
        assert f[C.TRAJ_TWIST].shape == (9, 6) and f[C.TRAJ].attrs[C.ATTR_TRAJ_DT] == 0.05
    manifest = json.loads((tmp_path / C.MANIFEST_NAME).read_text())
    assert manifest[C.MANIFEST_FORMAT] == C.BUFFER_FORMAT
    assert manifest[C.MANIFEST_DEMOS][0][C.ENTRY_FILE] == "demo_00000.h5"


@pytest.mark.parametrize(
    ("mutate", "cls", "field"),
    [
        (lambda d: d.obs_label.__setitem__((1, 2), np.nan), InvalidValueError, C.OBS_LABEL),
        (lambda d: setattr(d, "obs_rgb", d.obs_rgb[:-1]), ShapeError, C.OBS_RGB),
        (
            lambda d: setattr(d, "obs_depth", d.obs_depth.astype(np.float64)),
            ShapeError,
            C.OBS_DEPTH,
        ),
        (
            lambda d: setattr(d, "bottleneck_rgb", d.bottleneck_rgb.astype(np.float32)),
            ShapeError,
            C.BOTTLENECK_RGB,
        ),
        (
            lambda d: setattr(d, "traj_gripper", d.traj_gripper + 2),
            InvalidValueError,
            C.TRAJ_GRIPPER,
        ),
        (lambda d: setattr(d, "split", "test"), InvalidValueError, "split"),
        (lambda d: setattr(d, "dt", -1.0), InvalidValueError, "trajectory@dt"),
        (
            lambda d: setattr(d, "attributes", {"x": object()}),
            InvalidValueError,
            C.ATTR_ATTRIBUTES_JSON,
        ),
        (lambda d: setattr(d, "obs_pose", np.zeros((0, 4))), ShapeError, C.OBS_POSE),
    ],
)
def test_validate_names_field_and_expected(tmp_path, mutate, cls, field):
    d = random_demonstration(0)
    mutate(d)
    with pytest.raises(cls) as info:
        d.validate("demo_x.h5")
    e = info.value
    assert (e.path, e.field) == ("demo_x.h5", field)
    assert str(e).startswith(f"demo_x.h5: {field}: expected ")
    b = MemoryBuffer.create(tmp_path)
    with pytest.raises(cls):
        b.append(d)
    assert len(MemoryBuffer.open(tmp_path)) == 0 and not list(tmp_path.glob("*.h5"))


def test_nan_in_labels_on_disk_names_file_and_field(tmp_path):
    make_buffer(tmp_path, n=1)
    path = tmp_path / "demo_00000.h5"
    with h5py.File(path, "r+") as f:
        f[C.OBS_LABEL][2, 1] = np.nan
    with pytest.raises(InvalidValueError) as info:
        MemoryBuffer.open(tmp_path).load("demo_00000")
    assert info.value.path == str(path) and info.value.field == C.OBS_LABEL
    with pytest.raises(CorruptFileError, match=re.escape(C.OBS_LABEL)):
        list(MemoryBuffer.open(tmp_path).iter_observations("demo_00000"))


def test_truncated_file(tmp_path):
    make_buffer(tmp_path, n=2)
    path = tmp_path / "demo_00001.h5"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(CorruptFileError) as info:
        MemoryBuffer.open(tmp_path)
    assert info.value.path == str(path)
    with pytest.raises(CorruptFileError, match="demo_00001.h5"):
        read_demo_file(path)


def test_corrupt_image_bytes_fail_the_checksum(tmp_path):
    make_buffer(tmp_path, n=1, height=32, width=32)
    path = tmp_path / "demo_00000.h5"
    flip_bytes(path, [path.stat().st_size // 2])  # the images dominate the file
    b = MemoryBuffer.open(tmp_path)  # header intact
    with pytest.raises(CorruptFileError) as info:
        b.load("demo_00000")
    assert info.value.field.startswith(C.OBS) and info.value.path == str(path)
    assert [f for f, _ in b.verify()] == ["demo_00000.h5"]
    with pytest.raises(CorruptFileError, match="sha256"):
        MemoryBuffer.open(tmp_path, verify=True)


def test_unknown_schema_version(tmp_path):
    make_buffer(tmp_path, n=1)
    with h5py.File(tmp_path / "demo_00000.h5", "r+") as f:
        f.attrs[C.ATTR_SCHEMA_VERSION] = np.int64(7)
    with pytest.raises(SchemaVersionError) as info:
        MemoryBuffer.open(tmp_path)
    assert (info.value.field, info.value.expected, info.value.got) == ("@schema_version", "1", 7)
    doc = json.loads((tmp_path / C.MANIFEST_NAME).read_text())
    doc[C.MANIFEST_SCHEMA_VERSION] = 2
    (tmp_path / C.MANIFEST_NAME).write_text(json.dumps(doc))
    with pytest.raises(SchemaVersionError, match="manifest.json: schema_version"):
        MemoryBuffer.open(tmp_path)


def test_mismatched_shapes_on_disk(tmp_path):
    make_buffer(tmp_path, n=1, num_observations=4)
    with h5py.File(tmp_path / "demo_00000.h5", "r+") as f:
        del f[C.OBS_DEPTH]
        f[C.OBS_DEPTH] = np.zeros((4, 16, 15), np.float32)
    with pytest.raises(ShapeError) as info:
        MemoryBuffer.open(tmp_path)
    assert info.value.field == C.OBS_DEPTH and info.value.expected == "shape (4, 16, 16)"


def test_manifest_disagreeing_with_file(tmp_path):
    make_buffer(tmp_path, n=1)
    doc = json.loads((tmp_path / C.MANIFEST_NAME).read_text())
    doc[C.MANIFEST_DEMOS][0][C.ENTRY_NUM_OBSERVATIONS] = 99
    (tmp_path / C.MANIFEST_NAME).write_text(json.dumps(doc))
    with pytest.raises(
        CorruptFileError, match="num_observations: expected 99 \\(manifest\\), got 4"
    ):
        MemoryBuffer.open(tmp_path)
    (tmp_path / C.MANIFEST_NAME).write_text("{ half")
    with pytest.raises(CorruptFileError, match="valid JSON"):
        MemoryBuffer.open(tmp_path)


def test_skip_invalid_and_ignored(tmp_path):
    make_buffer(tmp_path, n=4)
    (tmp_path / "demo_00001.h5").write_bytes(b"\0" * 100)
    (tmp_path / "demo_00002.h5").unlink()
    (tmp_path / ".tmp-1-ab-demo_00004.h5").write_bytes(b"partial")
    (tmp_path / "demo_00005.h5").write_bytes(b"renamed, manifest not yet written")
    with pytest.raises(CorruptFileError):
        MemoryBuffer.open(tmp_path)
    b = MemoryBuffer.open(tmp_path, skip_invalid=True)
    assert b.names() == ["demo_00000", "demo_00003"]
    assert [f for f, _ in b.invalid] == ["demo_00001.h5", "demo_00002.h5"]
    assert "demo_00002.h5" in b.invalid[1][1] and "missing" in b.invalid[1][1]
    assert b.ignored == [".tmp-1-ab-demo_00004.h5", "demo_00005.h5"]
    assert b.append(random_demonstration(7)) == "demo_00006"  # never reuses an orphan's name
    assert b.names() == ["demo_00000", "demo_00003", "demo_00006"]


def test_create_semantics(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(BufferExistsError):
        MemoryBuffer.create(tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"
    MemoryBuffer.create(tmp_path / "a")
    assert len(MemoryBuffer.create(tmp_path / "a")) == 0  # an empty buffer is fine
    make_buffer(tmp_path / "full", n=1)
    with pytest.raises(BufferExistsError):
        MemoryBuffer.create(tmp_path / "full")
    assert len(MemoryBuffer.create(tmp_path / "full", exist_ok=True)) == 1
    with pytest.raises(BufferNotFoundError):
        MemoryBuffer.open(tmp_path / "nowhere")
    with pytest.raises(BufferNotFoundError, match="manifest.json"):
        MemoryBuffer.open(tmp_path / "mine")
    assert issubclass(BufferIOError, OSError) and issubclass(ShapeError, ValueError)


def test_features(tmp_path):
    b = make_buffer(tmp_path, n=3)
    h = "0123456789abcdef0123"
    rng = np.random.default_rng(0)
    f = {
        n: (rng.normal(size=(4, 8)).astype(np.float32), rng.normal(size=8).astype(np.float32))
        for n in b.names()
    }
    assert b.write_features("dino", h, {"demo_00002": f["demo_00002"]}) == "dino@0123456789ab"
    b.write_features("dino", h, {"demo_00000": f["demo_00000"]})  # merged into the same file
    b.write_features(
        "clip", "ffffffffffffffff", {n: (v[0][:, :4].copy(), v[1][:4].copy()) for n, v in f.items()}
    )
    assert b.feature_keys() == ["clip@ffffffffffff", "dino@0123456789ab"]
    got = MemoryBuffer.open(tmp_path).read_features("dino", h)
    assert sorted(got) == ["demo_00000", "demo_00002"]
    for n, (obs, bott) in got.items():
        assert obs.tobytes() == f[n][0].tobytes() and bott.tobytes() == f[n][1].tobytes()
    assert not list((tmp_path / "features").glob(".tmp-*"))
    with pytest.raises(BufferNotFoundError) as info:
        b.read_features("siglip", h)
    assert "clip@ffffffffffff" in str(info.value) and "siglip@0123456789ab" in str(info.value)
    with pytest.raises(ShapeError):  # demo_00001 has 4 observations
        b.write_features(
            "dino", h, {"demo_00001": (np.zeros((3, 8), np.float32), np.zeros(8, np.float32))}
        )
    with pytest.raises(InvalidValueError):
        b.write_features(
            "dino", h, {"demo_00009": (np.zeros((4, 8), np.float32), np.zeros(8, np.float32))}
        )
    with pytest.raises(InvalidValueError):  # a different dim for the same encoder
        b.write_features(
            "dino", h, {"demo_00001": (np.zeros((4, 3), np.float32), np.zeros(3, np.float32))}
        )
    with pytest.raises(
        InvalidValueError, match="weights_hash"
    ):  # same 12-char prefix, other weights
        b.read_features("dino", "0123456789abXXXX")
    with pytest.raises(InvalidValueError, match="encoder"):
        b.write_features("../x", h, {})
    # demo files are never rewritten by feature writes
    assert MemoryBuffer.open(tmp_path, verify=True).verify() == []


def _append_many(path: str, seed: int, n: int) -> None:
    b = MemoryBuffer.open(path)
    for i in range(n):
        b.append(random_demonstration(seed * 100 + i, height=8, width=8, num_observations=2))


@pytest.mark.slow  # three fresh interpreters importing rarbot
def test_concurrent_appenders(tmp_path):
    MemoryBuffer.create(tmp_path)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_append_many, args=(str(tmp_path), s, 4)) for s in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    b = MemoryBuffer.open(tmp_path, verify=True)
    assert len(b) == 12 and len(set(b.names())) == 12 and b.ignored == []


def test_errors_are_picklable():
    import pickle

    e = pickle.loads(pickle.dumps(ShapeError("f.h5", "observations/rgb", "uint8", "float32")))
    assert (
        isinstance(e, ValueError)
        and str(e) == "f.h5: observations/rgb: expected uint8, got float32"
    )
    assert issubclass(CorruptFileError, BufferError)


def test_schema_header_mirrors_constants():
    header = (Path(__file__).parents[2] / "cpp/include/rarbot/buffer_schema.h").read_text()
    values = dict(re.findall(r'constexpr std::string_view k(\w+) = "([^"]*)";', header))
    ints = dict(re.findall(r"constexpr int k(\w+) = (\d+);", header))

    def py_name(cpp: str) -> str:
        return re.sub(r"(?<!^)(?=[A-Z])", "_", cpp).upper()

    checked = 0
    for cpp, value in values.items():
        name = py_name(cpp)
        if name == "DEMO_NAME_PREFIX":
            assert C.DEMO_NAME_FORMAT.format(0).startswith(value)
        else:
            assert getattr(C, name) == value, name
        checked += 1
    for cpp, value in ints.items():
        name = py_name(cpp)
        if name == "DEMO_NAME_DIGITS":
            assert len(C.DEMO_NAME_FORMAT.format(0)) - len("demo_") == int(value)
        else:
            assert getattr(C, name) == int(value), name
    assert checked > 40
    assert re.findall(r'"(\w+)"', header.split("kSplits[]")[1].split(";")[0]) == list(C.SPLITS)
    assert re.findall(r'"(\w+)"', header.split("kTasks[]")[1].split(";")[0]) == list(C.TASKS)


def test_buffer_info_cli(tmp_path, capsys):
    from rarbot.cli import main

    make_buffer(tmp_path, n=2)
    assert main(["buffer-info", str(tmp_path), "--verify"]) == 0
    out = capsys.readouterr().out
    assert "2 demonstrations" in out and "demo_00001" in out and "splits: train=2" in out
    (tmp_path / "demo_00000.h5").write_bytes(b"junk")
    assert main(["buffer-info", str(tmp_path)]) == 1
    assert main(["buffer-info", str(tmp_path), "--skip-invalid"]) == 1
    assert "INVALID demo_00000.h5" in capsys.readouterr().out
