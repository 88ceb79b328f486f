"""Encoder features beside the observations: <buffer>/features/<encoder>@<hash12>.h5.

Demo files are never rewritten; each encoder (and weights version) gets its own file, with one
group per demonstration holding obs f32[I, D] and bottleneck f32[D]. Adding demos rewrites the
whole (small) feature file to a temporary name and renames it into place.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import h5py
import numpy as np

from rarbot import constants as C
from rarbot.buffer.atomic import atomic_path
from rarbot.buffer.demo_file import _PARSE_ERRORS, LIBVER
from rarbot.buffer.errors import (
    BufferError,
    CorruptFileError,
    InvalidValueError,
    SchemaVersionError,
    ShapeError,
)

ENCODER_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
HASH_RE = re.compile(rf"^[0-9A-Za-z]{{{C.FEAT_HASH_PREFIX_LEN},}}$")

Features = dict[str, tuple[np.ndarray, np.ndarray]]  # demo name -> (obs [I, D], bottleneck [D])


def feature_key(encoder: str, weights_hash: str) -> str:
    if not isinstance(encoder, str) or not ENCODER_RE.match(encoder):
        raise InvalidValueError(
            "<features>", "encoder", "a name of letters, digits, '._+-'", repr(encoder)
        )
    if not isinstance(weights_hash, str) or not HASH_RE.match(weights_hash):
        raise InvalidValueError(
            "<features>",
            "weights_hash",
            f"at least {C.FEAT_HASH_PREFIX_LEN} letters/digits",
            repr(weights_hash),
        )
    return f"{encoder}{C.FEAT_KEY_SEPARATOR}{weights_hash[: C.FEAT_HASH_PREFIX_LEN]}"


def feature_path(directory: Path, encoder: str, weights_hash: str) -> Path:
    return directory / C.FEATURES_DIR / (feature_key(encoder, weights_hash) + C.DEMO_SUFFIX)


def frame_feature_path(directory: Path, encoder: str, weights_hash: str) -> Path:
    """<buffer>/features/frames/<key>.h5: the features of the demonstrations' frames."""
    return (
        directory
        / C.FEATURES_DIR
        / C.FRAME_FEATURES_DIR
        / (feature_key(encoder, weights_hash) + C.DEMO_SUFFIX)
    )


def list_feature_keys(directory: Path, frames: bool = False) -> list[str]:
    d = directory / C.FEATURES_DIR
    if frames:
        d = d / C.FRAME_FEATURES_DIR
    if not d.is_dir():
        return []
    return sorted(
        p.stem for p in d.glob("*" + C.DEMO_SUFFIX) if not p.name.startswith(C.BUFFER_TMP_PREFIX)
    )


def check_features(source: str, feats: Features, num_obs: dict[str, int]) -> int:
    """Checks dtypes, shapes and finiteness against the buffer's demos; returns D."""
    dim = None
    for name, pair in feats.items():
        if name not in num_obs:
            raise InvalidValueError(
                source, name, "the name of a demonstration in the buffer", repr(name)
            )
        if not isinstance(pair, tuple | list) or len(pair) != 2:
            raise ShapeError(
                source, name, "a pair (obs [I, D], bottleneck [D])", type(pair).__name__
            )
        obs, bott = pair
        for field, a, nd in (
            (f"{name}/{C.FEAT_OBS}", obs, 2),
            (f"{name}/{C.FEAT_BOTTLENECK}", bott, 1),
        ):
            if not isinstance(a, np.ndarray) or a.dtype != np.float32 or a.ndim != nd:
                raise ShapeError(
                    source,
                    field,
                    f"a float32 array with {nd} dimensions",
                    getattr(a, "dtype", type(a).__name__),
                )
            if not np.isfinite(a).all():
                raise InvalidValueError(source, field, "finite values", "NaN or inf")
        dim = bott.shape[0] if dim is None else dim
        if obs.shape != (num_obs[name], dim) or bott.shape != (dim,):
            raise ShapeError(
                source,
                name,
                f"obs ({num_obs[name]}, {dim}) and bottleneck ({dim},)",
                (obs.shape, bott.shape),
            )
    if dim is not None and dim < 1:
        raise ShapeError(source, "dim", "D >= 1", dim)
    return dim or 0


FrameFeatures = dict[str, np.ndarray]  # demo name -> frames [T, D]


def check_frame_features(
    source: str, feats: FrameFeatures, num_steps: dict[str, int], dataset: str = C.FEAT_FRAMES
) -> int:
    """Checks dtypes, shapes (one row per trajectory step, or per approach step for dataset
    "approach") and finiteness; returns D."""
    dim = None
    for name, a in feats.items():
        if name not in num_steps:
            raise InvalidValueError(
                source, name, "the name of a demonstration with frames in the buffer", repr(name)
            )
        field = f"{name}/{dataset}"
        if not isinstance(a, np.ndarray) or a.dtype != np.float32 or a.ndim != 2:
            raise ShapeError(
                source, field, "a float32 array [T, D]", getattr(a, "dtype", type(a).__name__)
            )
        if not np.isfinite(a).all():
            raise InvalidValueError(source, field, "finite values", "NaN or inf")
        dim = a.shape[1] if dim is None else dim
        if a.shape != (num_steps[name], dim):
            raise ShapeError(source, field, f"shape ({num_steps[name]}, {dim})", a.shape)
    if dim is not None and dim < 1:
        raise ShapeError(source, "dim", "D >= 1", dim)
    return dim or 0


def read_feature_file(
    path: Path,
    weights_hash: str | None = None,
    frames: bool = False,
    approach: FrameFeatures | None = None,
) -> tuple[dict, Features | FrameFeatures]:
    """Returns (root attrs, features); checks the format, the full weights hash and every shape.
    frames=True reads a frame feature file: {demo: frames [T, D]}, and into `approach` (when
    given) {demo: approach [A, D]} of the demos that have one."""
    field = "file"
    try:
        with h5py.File(path, "r") as f:
            attrs = {}
            for key in (
                C.ATTR_FORMAT,
                C.ATTR_SCHEMA_VERSION,
                C.FEAT_ATTR_ENCODER,
                C.FEAT_ATTR_WEIGHTS_HASH,
                C.FEAT_ATTR_DIM,
            ):
                field = f"@{key}"
                if key not in f.attrs:
                    raise CorruptFileError(path, field, "a root attribute", "missing")
                v = f.attrs[key]
                attrs[key] = (
                    v.decode()
                    if isinstance(v, bytes | np.bytes_)
                    else (int(v) if isinstance(v, np.integer) else v)
                )
            if attrs[C.ATTR_FORMAT] != C.FEAT_FORMAT:
                raise CorruptFileError(
                    path, f"@{C.ATTR_FORMAT}", repr(C.FEAT_FORMAT), repr(attrs[C.ATTR_FORMAT])
                )
            if attrs[C.ATTR_SCHEMA_VERSION] != C.BUFFER_SCHEMA_VERSION:
                raise SchemaVersionError(
                    path,
                    f"@{C.ATTR_SCHEMA_VERSION}",
                    str(C.BUFFER_SCHEMA_VERSION),
                    attrs[C.ATTR_SCHEMA_VERSION],
                )
            if weights_hash is not None and attrs[C.FEAT_ATTR_WEIGHTS_HASH] != weights_hash:
                raise InvalidValueError(
                    path,
                    f"@{C.FEAT_ATTR_WEIGHTS_HASH}",
                    repr(weights_hash),
                    repr(attrs[C.FEAT_ATTR_WEIGHTS_HASH]),
                )
            dim = attrs[C.FEAT_ATTR_DIM]
            if not isinstance(dim, int) or not 1 <= dim <= 1 << 20:
                raise CorruptFileError(
                    path, f"@{C.FEAT_ATTR_DIM}", "a dimension in 1..2^20", repr(dim)
                )
            # Corrupt dims must not turn into a giant allocation (as in demo files): both writers
            # store features uncompressed, so all rows fit in the file's bytes, and row indices
            # are int32 (the C++ FeatureSet and retrieval index).
            rows_left, rows = os.path.getsize(path) // (4 * dim), 0
            feats: Features = {}
            for name in f:
                if frames:
                    field = f"{name}/{C.FEAT_FRAMES}"
                    a = np.ascontiguousarray(f[name][C.FEAT_FRAMES][()], dtype=np.float32)
                    if a.ndim != 2 or a.shape[1] != dim:
                        raise ShapeError(path, field, f"shape (T, {dim})", a.shape)
                    feats[name] = a
                    if approach is not None and C.FEAT_APPROACH in f[name]:
                        field = f"{name}/{C.FEAT_APPROACH}"
                        b = np.ascontiguousarray(f[name][C.FEAT_APPROACH][()], dtype=np.float32)
                        if b.ndim != 2 or b.shape[1] != dim:
                            raise ShapeError(path, field, f"shape (A, {dim})", b.shape)
                        approach[name] = b
                    continue
                field = f"{name}/{C.FEAT_OBS}"
                obs_ds = f[name][C.FEAT_OBS]
                field = f"{name}/{C.FEAT_BOTTLENECK}"
                bott_ds = f[name][C.FEAT_BOTTLENECK]
                if len(obs_ds.shape) != 2 or obs_ds.shape[1] != dim or bott_ds.shape != (dim,):
                    raise ShapeError(
                        path,
                        name,
                        f"obs (I, {dim}) and bottleneck ({dim},)",
                        (obs_ds.shape, bott_ds.shape),
                    )
                n = obs_ds.shape[0]
                if n + 1 > rows_left:  # its obs rows and its bottleneck row
                    raise CorruptFileError(
                        path,
                        f"{name}/{C.FEAT_OBS}",
                        f"a row count consistent with the file size "
                        f"({os.path.getsize(path)} bytes, {4 * dim} per row)",
                        f"{n} rows",
                    )
                rows_left, rows = rows_left - n - 1, rows + n + 1
                if rows > 2**31 - 1:
                    raise CorruptFileError(
                        path,
                        f"{name}/{C.FEAT_OBS}",
                        "at most 2^31 - 1 rows in the file",
                        f"{rows} rows up to this dataset",
                    )
                field = f"{name}/{C.FEAT_OBS}"
                obs = np.ascontiguousarray(obs_ds[()], dtype=np.float32)
                field = f"{name}/{C.FEAT_BOTTLENECK}"
                bott = np.ascontiguousarray(bott_ds[()], dtype=np.float32)
                feats[name] = (obs, bott)
    except BufferError:
        raise
    except _PARSE_ERRORS as exc:
        raise CorruptFileError(
            path, field, "a readable feature file", f"{type(exc).__name__}: {exc}"
        ) from exc
    return attrs, feats


def write_feature_file(
    path: Path,
    encoder: str,
    weights_hash: str,
    dim: int,
    feats: Features | FrameFeatures,
    frames: bool = False,
    approach: FrameFeatures | None = None,
) -> None:
    """Writes the whole feature file atomically (the caller holds the buffer lock); frames=True
    writes a frame feature file ({demo: frames [T, D]}, and `approach` [A, D] beside them)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w-", libver=LIBVER) as f:
            f.attrs[C.ATTR_FORMAT] = C.FEAT_FORMAT
            f.attrs[C.ATTR_SCHEMA_VERSION] = np.int64(C.BUFFER_SCHEMA_VERSION)
            f.attrs[C.FEAT_ATTR_ENCODER] = encoder
            f.attrs[C.FEAT_ATTR_WEIGHTS_HASH] = weights_hash
            f.attrs[C.FEAT_ATTR_DIM] = np.int64(dim)
            for name in sorted(feats):
                g = f.create_group(name)
                if frames:
                    g.create_dataset(C.FEAT_FRAMES, data=feats[name])
                    if approach and name in approach:
                        g.create_dataset(C.FEAT_APPROACH, data=approach[name])
                    continue
                obs, bott = feats[name]
                g.create_dataset(C.FEAT_OBS, data=obs)
                g.create_dataset(C.FEAT_BOTTLENECK, data=bott)
