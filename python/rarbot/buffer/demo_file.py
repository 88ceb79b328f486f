"""One demonstration <-> one HDF5 file (h5py). The C++ reader/writer uses the same layout.

Every dataset is chunked (one chunk per image), by default with a Fletcher-32 checksum per
chunk, so flipped bytes in the data are detected on read, not returned as silently wrong pixels.
Files are written with HDF5 format bounds readable by HDF5 1.10 (the C++ side's library).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from rarbot import constants as C
from rarbot.buffer.demonstration import Demonstration
from rarbot.buffer.errors import BufferError, CorruptFileError, SchemaVersionError, ShapeError

LIBVER = ("earliest", "v110")  # readable by libhdf5 1.10 (Debian), whatever h5py bundles
# What a malformed file can make h5py/numpy raise; all become CorruptFileError.
_PARSE_ERRORS = (
    OSError,
    KeyError,
    ValueError,
    TypeError,
    RuntimeError,
    IndexError,
    AttributeError,
    UnicodeDecodeError,
    OverflowError,
    MemoryError,
)


@dataclass(frozen=True)
class DemoHeader:
    """What open() checks of each file without reading the images."""

    object_id: str
    object_class: str
    task: str
    split: str
    image_height: int
    image_width: int
    num_observations: int
    num_steps: int
    has_frames: bool = False  # trajectory/rgb and trajectory/depth, one per step
    num_approach_steps: int = 0  # A of approach/ (0: no approach)


def write_demo_file(
    path: Path, demo: Demonstration, gzip_level: int = 0, checksum: bool = True
) -> None:
    """Writes `demo` (validated by the caller) to a new file at `path`.

    checksum: a Fletcher-32 per chunk, so flipped bytes fail on read (about half the read speed).
    """
    h, w = demo.image_size
    img = (
        {"compression": "gzip", "compression_opts": gzip_level, "shuffle": True}
        if gzip_level
        else {}
    )
    with h5py.File(path, "w-", libver=LIBVER) as f:
        f.attrs[C.ATTR_FORMAT] = C.DEMO_FORMAT
        f.attrs[C.ATTR_SCHEMA_VERSION] = np.int64(C.BUFFER_SCHEMA_VERSION)
        f.attrs[C.ATTR_OBJECT_ID] = demo.object_id
        f.attrs[C.ATTR_OBJECT_CLASS] = demo.object_class
        f.attrs[C.ATTR_TASK] = demo.task
        f.attrs[C.ATTR_SPLIT] = demo.split
        f.attrs[C.ATTR_IMAGE_HEIGHT] = np.int64(h)
        f.attrs[C.ATTR_IMAGE_WIDTH] = np.int64(w)
        f.attrs[C.ATTR_ATTRIBUTES_JSON] = demo.attributes_json()

        def put(name, data, chunks, **kw):
            f.create_dataset(name, data=data, chunks=chunks, fletcher32=checksum, **kw)

        put(C.BOTTLENECK_POSE, demo.bottleneck_pose, (4,))
        put(C.BOTTLENECK_RGB, demo.bottleneck_rgb, (h, w, 3), **img)
        put(C.BOTTLENECK_DEPTH, demo.bottleneck_depth, (h, w), **img)
        n = demo.num_observations
        put(C.OBS_RGB, demo.obs_rgb, (1, h, w, 3), **img)
        put(C.OBS_DEPTH, demo.obs_depth, (1, h, w), **img)
        put(C.OBS_POSE, demo.obs_pose, (n, 4))
        put(C.OBS_LABEL, demo.obs_label, (n, 4))
        t = demo.num_steps
        put(C.TRAJ_TWIST, demo.traj_twist, (t, 6))
        put(C.TRAJ_GRIPPER, demo.traj_gripper, (t,))
        f[C.TRAJ].attrs[C.ATTR_TRAJ_DT] = np.float64(demo.dt)
        if demo.has_frames:
            put(C.TRAJ_RGB, demo.traj_rgb, (1, h, w, 3), **img)
            put(C.TRAJ_DEPTH, demo.traj_depth, (1, h, w), **img)
        if demo.has_approach:
            a = demo.num_approach_steps
            put(C.APPROACH_TWIST, demo.approach_twist, (a, 6))
            put(C.APPROACH_GRIPPER, demo.approach_gripper, (a,))
            put(C.APPROACH_RGB, demo.approach_rgb, (1, h, w, 3), **img)
            put(C.APPROACH_DEPTH, demo.approach_depth, (1, h, w), **img)
        f.flush()


def _attr(f: h5py.File, path: Path, key: str, kind: type):
    if key not in f.attrs:
        raise CorruptFileError(path, f"@{key}", "a root attribute", "missing")
    value = f.attrs[key]
    if isinstance(value, bytes | np.bytes_):
        value = value.decode("utf-8")
    if kind is str:
        if not isinstance(value, str):
            raise CorruptFileError(path, f"@{key}", "a string attribute", repr(value))
        return value
    if isinstance(value, np.ndarray) and value.shape in ((), (1,)):
        value = value.reshape(()).item()
    if not isinstance(value, int | np.integer) or isinstance(value, bool):
        raise CorruptFileError(path, f"@{key}", "an integer attribute", repr(value))
    return int(value)


def _dataset(
    f: h5py.File, path: Path, key: str, kind: str, itemsize: int, shape: tuple
) -> h5py.Dataset:
    if key not in f or not isinstance(f[key], h5py.Dataset):
        raise CorruptFileError(path, key, "a dataset", "missing")
    ds = f[key]
    if ds.dtype.kind != kind or ds.dtype.itemsize != itemsize:
        raise ShapeError(path, key, f"dtype {np.dtype(f'{kind}{itemsize}').name}", ds.dtype)
    if len(ds.shape) != len(shape) or any(
        s is not None and s != g for s, g in zip(shape, ds.shape, strict=False)
    ):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(path, key, f"shape {want}", ds.shape)
    return ds


def _header(f: h5py.File, path: Path) -> DemoHeader:
    fmt = _attr(f, path, C.ATTR_FORMAT, str)
    if fmt != C.DEMO_FORMAT:
        raise CorruptFileError(path, f"@{C.ATTR_FORMAT}", repr(C.DEMO_FORMAT), repr(fmt))
    version = _attr(f, path, C.ATTR_SCHEMA_VERSION, int)
    if version != C.BUFFER_SCHEMA_VERSION:
        raise SchemaVersionError(
            path, f"@{C.ATTR_SCHEMA_VERSION}", str(C.BUFFER_SCHEMA_VERSION), version
        )
    h = _attr(f, path, C.ATTR_IMAGE_HEIGHT, int)
    w = _attr(f, path, C.ATTR_IMAGE_WIDTH, int)
    if h < 1 or w < 1:
        raise ShapeError(path, f"@{C.ATTR_IMAGE_HEIGHT}", "a positive image size", (h, w))
    _dataset(f, path, C.BOTTLENECK_POSE, "f", 8, (4,))
    _dataset(f, path, C.BOTTLENECK_RGB, "u", 1, (h, w, 3))
    _dataset(f, path, C.BOTTLENECK_DEPTH, "f", 4, (h, w))
    n = _dataset(f, path, C.OBS_POSE, "f", 8, (None, 4)).shape[0]
    _dataset(f, path, C.OBS_LABEL, "f", 8, (n, 4))
    _dataset(f, path, C.OBS_RGB, "u", 1, (n, h, w, 3))
    _dataset(f, path, C.OBS_DEPTH, "f", 4, (n, h, w))
    t = _dataset(f, path, C.TRAJ_TWIST, "f", 8, (None, 6)).shape[0]
    _dataset(f, path, C.TRAJ_GRIPPER, "f", 8, (t,))
    # The frames are optional (older files, a robot that recorded none), but never half there.
    has_rgb, has_depth = C.TRAJ_RGB in f, C.TRAJ_DEPTH in f
    if has_rgb != has_depth:
        present, missing = (C.TRAJ_RGB, C.TRAJ_DEPTH) if has_rgb else (C.TRAJ_DEPTH, C.TRAJ_RGB)
        raise CorruptFileError(
            path, missing, f"a dataset beside {present} (the frames are both or neither)", "missing"
        )
    if has_rgb:
        _dataset(f, path, C.TRAJ_RGB, "u", 1, (t, h, w, 3))
        _dataset(f, path, C.TRAJ_DEPTH, "f", 4, (t, h, w))
    # The approach: all four datasets or none, and only beside the trajectory's frames.
    a = 0
    if C.APPROACH in f:
        for key in (C.APPROACH_TWIST, C.APPROACH_GRIPPER, C.APPROACH_RGB, C.APPROACH_DEPTH):
            if key not in f:
                raise CorruptFileError(
                    path,
                    key,
                    f"a dataset of the {C.APPROACH} group (twist, gripper, rgb and depth: "
                    "all or none)",
                    "missing",
                )
        if not has_rgb:
            raise CorruptFileError(
                path, C.TRAJ_RGB, f"the trajectory's frames beside {C.APPROACH}", "missing"
            )
        a = _dataset(f, path, C.APPROACH_TWIST, "f", 8, (None, 6)).shape[0]
        if a < 1:
            raise ShapeError(path, C.APPROACH_TWIST, "A >= 1 approach steps", a)
        _dataset(f, path, C.APPROACH_GRIPPER, "f", 8, (a,))
        _dataset(f, path, C.APPROACH_RGB, "u", 1, (a, h, w, 3))
        _dataset(f, path, C.APPROACH_DEPTH, "f", 4, (a, h, w))
    # Corrupt dims must not turn into a giant allocation: even gzip does not shrink data 1000x.
    file_bytes = os.path.getsize(path)
    if (n + (t if has_rgb else 0) + a) * h * w * 7 + (t + a) * 56 > 1000 * file_bytes + (1 << 20):
        raise CorruptFileError(
            path,
            C.OBS_POSE,
            "dataset sizes consistent with the file size",
            f"{n} observations and {t} steps in {file_bytes} bytes",
        )
    return DemoHeader(
        object_id=_attr(f, path, C.ATTR_OBJECT_ID, str),
        object_class=_attr(f, path, C.ATTR_OBJECT_CLASS, str),
        task=_attr(f, path, C.ATTR_TASK, str),
        split=_attr(f, path, C.ATTR_SPLIT, str),
        image_height=h,
        image_width=w,
        num_observations=int(n),
        num_steps=int(t),
        has_frames=bool(has_rgb),
        num_approach_steps=int(a),
    )


def _open(path: Path) -> h5py.File:
    try:
        return h5py.File(path, "r")
    except FileNotFoundError as exc:
        raise CorruptFileError(path, "file", "an existing HDF5 file", "missing") from exc
    except _PARSE_ERRORS as exc:
        raise CorruptFileError(
            path, "file", "a readable HDF5 file", f"{type(exc).__name__}: {exc}"
        ) from exc


class _Reading:
    """Tracks the field being read so any parse error names it."""

    def __init__(self, path: Path):
        self.path = path
        self.field = "file"

    def read(self, f: h5py.File, key: str, sel=()) -> np.ndarray:
        self.field = key
        return np.ascontiguousarray(f[key][sel])


def read_demo_header(path: Path) -> DemoHeader:
    """Checks the attributes, dtypes and shapes of a demonstration file (no image read)."""
    with _open(path) as f:
        try:
            return _header(f, path)
        except BufferError:
            raise
        except _PARSE_ERRORS as exc:
            raise CorruptFileError(
                path, "header", "a readable demonstration header", f"{type(exc).__name__}: {exc}"
            ) from exc


def read_demo_file(path: Path, observations: bool = True) -> Demonstration:
    """Reads and validates a demonstration; observations=False skips the alignment data (I = 0)
    and the trajectory's and the approach's frames (not the approach's twists)."""
    r = _Reading(path)
    with _open(path) as f:
        try:
            hd = _header(f, path)
            h, w = hd.image_height, hd.image_width
            r.field = f"@{C.ATTR_ATTRIBUTES_JSON}"
            attrs_text = _attr(f, path, C.ATTR_ATTRIBUTES_JSON, str)
            attributes = json.loads(attrs_text)
            if not isinstance(attributes, dict):
                raise CorruptFileError(path, r.field, "a JSON object", type(attributes).__name__)
            r.field = f"{C.TRAJ}@{C.ATTR_TRAJ_DT}"
            if C.ATTR_TRAJ_DT not in f[C.TRAJ].attrs:
                raise CorruptFileError(path, r.field, "the replay time step attribute", "missing")
            dt = float(np.asarray(f[C.TRAJ].attrs[C.ATTR_TRAJ_DT]).reshape(()))
            sel = slice(None) if observations else slice(0, 0)
            demo = Demonstration(
                object_id=hd.object_id,
                object_class=hd.object_class,
                task=hd.task,
                split=hd.split,
                bottleneck_pose=r.read(f, C.BOTTLENECK_POSE).astype(np.float64, copy=False),
                bottleneck_rgb=r.read(f, C.BOTTLENECK_RGB),
                bottleneck_depth=r.read(f, C.BOTTLENECK_DEPTH).astype(np.float32, copy=False),
                obs_rgb=r.read(f, C.OBS_RGB, sel)
                if observations
                else np.zeros((0, h, w, 3), np.uint8),
                obs_depth=r.read(f, C.OBS_DEPTH, sel).astype(np.float32, copy=False)
                if observations
                else np.zeros((0, h, w), np.float32),
                obs_pose=r.read(f, C.OBS_POSE, sel).astype(np.float64, copy=False)
                if observations
                else np.zeros((0, 4)),
                obs_label=r.read(f, C.OBS_LABEL, sel).astype(np.float64, copy=False)
                if observations
                else np.zeros((0, 4)),
                traj_twist=r.read(f, C.TRAJ_TWIST).astype(np.float64, copy=False),
                traj_gripper=r.read(f, C.TRAJ_GRIPPER).astype(np.float64, copy=False),
                dt=dt,
                attributes=attributes,
                traj_rgb=r.read(f, C.TRAJ_RGB) if observations and hd.has_frames else None,
                traj_depth=r.read(f, C.TRAJ_DEPTH).astype(np.float32, copy=False)
                if observations and hd.has_frames
                else None,
            )
            if hd.num_approach_steps:
                demo.approach_twist = r.read(f, C.APPROACH_TWIST).astype(np.float64, copy=False)
                demo.approach_gripper = r.read(f, C.APPROACH_GRIPPER).astype(np.float64, copy=False)
                if observations:
                    demo.approach_rgb = r.read(f, C.APPROACH_RGB)
                    demo.approach_depth = r.read(f, C.APPROACH_DEPTH).astype(np.float32, copy=False)
        except BufferError:
            raise
        except _PARSE_ERRORS as exc:
            raise CorruptFileError(
                path, r.field, "readable data (checksum, size)", f"{type(exc).__name__}: {exc}"
            ) from exc
    return demo.validate(str(path), observations=observations)


@dataclass
class ObservationBatch:
    start: int  # index of the first observation of the batch
    rgb: np.ndarray  # (B, H, W, 3) uint8
    depth: np.ndarray  # (B, H, W) float32
    pose: np.ndarray  # (B, 4) float64
    label: np.ndarray  # (B, 4) float64


def iter_observation_batches(path: Path, batch: int = 256) -> Iterator[ObservationBatch]:
    """Streams the observations of one file in slices of `batch`, each checked for finite values."""
    if batch < 1:
        raise ValueError(f"batch: expected >= 1, got {batch}")
    r = _Reading(path)
    with _open(path) as f:
        try:
            n = _header(f, path).num_observations
            for start in range(0, n, batch):
                sl = slice(start, min(n, start + batch))
                out = ObservationBatch(
                    start,
                    r.read(f, C.OBS_RGB, sl),
                    r.read(f, C.OBS_DEPTH, sl).astype(np.float32, copy=False),
                    r.read(f, C.OBS_POSE, sl).astype(np.float64, copy=False),
                    r.read(f, C.OBS_LABEL, sl).astype(np.float64, copy=False),
                )
                for key, a in (
                    (C.OBS_DEPTH, out.depth),
                    (C.OBS_POSE, out.pose),
                    (C.OBS_LABEL, out.label),
                ):
                    if not np.isfinite(a).all():
                        raise CorruptFileError(
                            path,
                            key,
                            "finite values",
                            f"non-finite in observations {start}..{sl.stop - 1}",
                        )
                yield out
        except BufferError:
            raise
        except _PARSE_ERRORS as exc:
            raise CorruptFileError(
                path, r.field, "readable data (checksum, size)", f"{type(exc).__name__}: {exc}"
            ) from exc


SEGMENTS = ("all", "trajectory", "approach")


@dataclass
class DemoFrames:
    """A demonstration's frames with the action taken at each (the baselines' training data):
    the rows of the segment read, in time order (segment "all": the approach, then the
    trajectory)."""

    rgb: np.ndarray  # (N, H, W, 3) uint8, the wrist observation before step t
    depth: np.ndarray  # (N, H, W) float32
    twist: np.ndarray  # (N, 6) float64, the step's end-effector twist
    gripper: np.ndarray  # (N,) float64
    dt: float
    # how many leading rows are the approach's (0 for segment "trajectory" or a demo without one)
    approach_steps: int = 0


def read_demo_frames(path: Path, segment: str = "all") -> DemoFrames:
    """The frames and actions of one file without its alignment observations.

    segment: "all" (the approach, when recorded, then the trajectory), "trajectory" (from b^W
    on) or "approach" (start pose to b^W). A file recorded without frames raises ShapeError
    naming trajectory/rgb; segment "approach" of a file without an approach names approach/rgb.
    """
    if segment not in SEGMENTS:
        raise ValueError(f"segment: expected one of {SEGMENTS}, got {segment!r}")
    r = _Reading(path)
    with _open(path) as f:
        try:
            hd = _header(f, path)
            if not hd.has_frames:
                raise ShapeError(
                    path,
                    C.TRAJ_RGB,
                    "the wrist observation at every step (a demonstration recorded with frames)",
                    "no frames",
                )
            if segment == "approach" and not hd.num_approach_steps:
                raise ShapeError(
                    path,
                    C.APPROACH_RGB,
                    "the approach from the episode's start pose (collected with approach)",
                    "no approach",
                )
            r.field = f"{C.TRAJ}@{C.ATTR_TRAJ_DT}"
            dt = float(np.asarray(f[C.TRAJ].attrs[C.ATTR_TRAJ_DT]).reshape(()))
            parts = []
            if segment in ("all", "approach") and hd.num_approach_steps:
                parts.append(
                    (C.APPROACH_RGB, C.APPROACH_DEPTH, C.APPROACH_TWIST, C.APPROACH_GRIPPER)
                )
            if segment in ("all", "trajectory"):
                parts.append((C.TRAJ_RGB, C.TRAJ_DEPTH, C.TRAJ_TWIST, C.TRAJ_GRIPPER))
            cols = [[r.read(f, key) for key in keys] for keys in parts]
        except BufferError:
            raise
        except _PARSE_ERRORS as exc:
            raise CorruptFileError(
                path, r.field, "readable data (checksum, size)", f"{type(exc).__name__}: {exc}"
            ) from exc

    def cat(j: int, dtype) -> np.ndarray:
        arrays = [c[j] for c in cols]
        return (np.concatenate(arrays) if len(arrays) > 1 else arrays[0]).astype(dtype, copy=False)

    out = DemoFrames(
        rgb=cat(0, np.uint8),
        depth=cat(1, np.float32),
        twist=cat(2, np.float64),
        gripper=cat(3, np.float64),
        dt=dt,
        approach_steps=hd.num_approach_steps if segment != "trajectory" else 0,
    )
    for keys, c in zip(parts, cols, strict=True):
        for key, a in ((keys[1], c[1]), (keys[2], c[2])):  # depth, twist
            if not np.isfinite(a).all():
                raise CorruptFileError(path, key, "finite values", "NaN or inf")
    return out
