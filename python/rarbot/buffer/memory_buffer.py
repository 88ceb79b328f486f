"""MemoryBuffer: a directory of demonstration files listed by manifest.json (h5py side)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from rarbot import constants as C
from rarbot.buffer.atomic import atomic_path, buffer_lock, sha256_file
from rarbot.buffer.demo_file import (
    SEGMENTS,
    DemoFrames,
    ObservationBatch,
    iter_observation_batches,
    read_demo_file,
    read_demo_frames,
    read_demo_header,
    write_demo_file,
)
from rarbot.buffer.demonstration import MEMORY, Demonstration
from rarbot.buffer.errors import (
    BufferError,
    BufferExistsError,
    BufferIOError,
    BufferNotFoundError,
    CorruptFileError,
    InvalidValueError,
    ManifestError,
    ShapeError,
)
from rarbot.buffer.features import (
    Features,
    FrameFeatures,
    check_features,
    check_frame_features,
    feature_key,
    feature_path,
    frame_feature_path,
    list_feature_keys,
    read_feature_file,
    write_feature_file,
)
from rarbot.buffer.manifest import DemoEntry, demo_index, read_manifest, write_manifest

_OWN_NAMES = {C.MANIFEST_NAME, C.BUFFER_LOCK_NAME, C.FEATURES_DIR, C.STAGING_DIR}


class MemoryBuffer:
    """One buffer directory. Open with MemoryBuffer.open(path) or MemoryBuffer.create(path).

    Appends are crash-safe (new file, then manifest, both by atomic rename) and serialised across
    processes by an flock on <buffer>/.lock, shared with the C++ MemoryBuffer.
    """

    def __init__(
        self,
        path: Path,
        entries: list[DemoEntry],
        invalid: list[tuple[str, str]],
        ignored: list[str],
    ):
        self.path = Path(path)
        self._entries = entries
        self.invalid = invalid  # (file, reason) of manifest entries skipped by skip_invalid
        self.ignored = ignored  # files in the directory that the manifest does not list

    # ---- opening ----
    @classmethod
    def create(cls, path: str | os.PathLike, exist_ok: bool = False) -> MemoryBuffer:
        """Creates an empty buffer; an existing empty dir or empty buffer is fine.

        A non-empty buffer raises BufferExistsError (or is opened when exist_ok); any other
        non-empty directory raises BufferExistsError.
        """
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise BufferExistsError(path, "path", "a directory or nothing", "a file")
        if path.is_dir() and any(path.iterdir()):
            if not (path / C.MANIFEST_NAME).exists():
                raise BufferExistsError(
                    path,
                    "path",
                    "an empty directory or a buffer",
                    f"a non-buffer directory with {sorted(p.name for p in path.iterdir())[:5]}",
                )
            existing = cls.open(path)
            if len(existing) == 0 or exist_ok:
                return existing
            raise BufferExistsError(
                path,
                "path",
                "an empty buffer (or exist_ok=True)",
                f"a buffer with {len(existing)} demonstrations",
            )
        try:
            path.mkdir(parents=True, exist_ok=True)
            with buffer_lock(path):
                if not (path / C.MANIFEST_NAME).exists():
                    write_manifest(path, [])
        except OSError as exc:
            raise BufferIOError(path, "path", "a directory that can be created", exc) from exc
        return cls.open(path)

    @classmethod
    def open(
        cls, path: str | os.PathLike, skip_invalid: bool = False, verify: bool = False
    ) -> MemoryBuffer:
        """Checks the manifest and every listed file's header (and sha256 when verify)."""
        path = Path(path)
        if not path.is_dir():
            raise BufferNotFoundError(
                path,
                "path",
                "a buffer directory",
                "missing" if not path.exists() else "not a directory",
            )
        entries, invalid = cls._check_entries(path, read_manifest(path), skip_invalid, verify)
        listed = {e.file for e in read_manifest(path)} if invalid else {e.file for e in entries}
        ignored = sorted(
            p.name for p in path.iterdir() if p.name not in _OWN_NAMES and p.name not in listed
        )
        return cls(path, entries, invalid, ignored)

    @staticmethod
    def _check_entries(path: Path, entries: list[DemoEntry], skip_invalid: bool, verify: bool):
        good, invalid = [], []
        for e in entries:
            file = path / e.file
            try:
                hd = read_demo_header(file)
                for field, want, got in (
                    (C.ENTRY_OBJECT_ID, e.object_id, hd.object_id),
                    (C.ENTRY_OBJECT_CLASS, e.object_class, hd.object_class),
                    (C.ENTRY_TASK, e.task, hd.task),
                    (C.ENTRY_SPLIT, e.split, hd.split),
                    (C.ENTRY_NUM_OBSERVATIONS, e.num_observations, hd.num_observations),
                    (C.ENTRY_IMAGE_HEIGHT, e.image_height, hd.image_height),
                    (C.ENTRY_IMAGE_WIDTH, e.image_width, hd.image_width),
                ):
                    if want != got:
                        raise ManifestError(file, field, f"{want!r} (manifest)", repr(got))
                if verify and (digest := sha256_file(file)) != e.sha256:
                    raise CorruptFileError(file, C.ENTRY_SHA256, f"{e.sha256} (manifest)", digest)
                good.append(e)
            except BufferError as exc:
                if not skip_invalid:
                    raise
                invalid.append((e.file, str(exc)))
        return good, invalid

    # ---- reading ----
    @property
    def entries(self) -> list[DemoEntry]:
        return list(self._entries)

    def names(self) -> list[str]:
        return [e.name for e in self._entries]

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return any(e.name == name for e in self._entries)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def entry(self, name: str) -> DemoEntry:
        for e in self._entries:
            if e.name == name:
                return e
        raise BufferNotFoundError(
            self.path / C.MANIFEST_NAME,
            "name",
            f"one of {len(self)} demonstrations ({', '.join(self.names()[:5])}...)",
            repr(name),
        )

    def load(self, name: str, observations: bool = True) -> Demonstration:
        """Reads one demonstration; observations=False reads only the bottleneck and trajectory."""
        return read_demo_file(self.path / self.entry(name).file, observations=observations)

    def has_frames(self, name: str) -> bool:
        """Whether the demonstration was recorded with its frames (trajectory/rgb, depth)."""
        return read_demo_header(self.path / self.entry(name).file).has_frames

    def has_approach(self, name: str) -> bool:
        """Whether the demonstration holds its approach from the episode's start pose (approach/)."""
        return read_demo_header(self.path / self.entry(name).file).num_approach_steps > 0

    def load_frames(self, name: str, segment: str = "all") -> DemoFrames:
        """A demonstration's frames and per-step actions, without its alignment observations.

        segment: "all" (the approach from the episode's start pose, when recorded, then the
        trajectory from b^W), "trajectory" or "approach"; `approach_steps` of the result counts
        the approach's leading rows. ShapeError naming the file and trajectory/rgb when it was
        recorded without frames, approach/rgb for segment "approach" without an approach."""
        return read_demo_frames(self.path / self.entry(name).file, segment)

    def demos_per_object(self, n: int) -> list[str]:
        """The names of the first n demonstrations of each object (object_id), in the buffer's
        order; n = 0: every demonstration. The memory restriction "one demonstration per object
        unless told" (RuntimeConfig.demos_per_object, rarbot train-bc --demos-per-object)."""
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise ValueError(f"demos_per_object: expected an integer >= 0, got {n!r}")
        seen: dict[str, int] = {}
        names = []
        for e in self.entries:
            k = seen.get(e.object_id, 0)
            if n == 0 or k < n:
                names.append(e.name)
            seen[e.object_id] = k + 1
        return names

    def iter_observations(self, name: str, batch: int = 256) -> Iterator[ObservationBatch]:
        """Streams a demonstration's observations in slices of `batch` (start, rgb, depth, pose, label)."""
        return iter_observation_batches(self.path / self.entry(name).file, batch)

    def verify(self) -> list[tuple[str, str]]:
        """Hashes every listed file; returns (file, reason) for those that differ from the manifest."""
        return self._check_entries(self.path, self._entries, True, True)[1]

    # ---- writing ----
    def append(self, demo: Demonstration, gzip_level: int = 0, checksum: bool = True) -> str:
        """Validates and writes `demo` as a new file, then the manifest; returns its name."""
        demo.validate(MEMORY)
        if not 0 <= gzip_level <= 9:
            raise InvalidValueError(MEMORY, "gzip_level", "0 (off) to 9", gzip_level)
        with buffer_lock(self.path):
            entries = read_manifest(self.path)  # other processes may have appended
            used = [demo_index(e.name) for e in entries]
            used += [
                demo_index(p.name[: -len(C.DEMO_SUFFIX)])
                for p in self.path.glob("demo_*" + C.DEMO_SUFFIX)
            ]
            index = max((i for i in used if i is not None), default=-1) + 1
            name = C.DEMO_NAME_FORMAT.format(index)
            final = self.path / (name + C.DEMO_SUFFIX)
            with atomic_path(final) as tmp:
                try:
                    write_demo_file(tmp, demo, gzip_level, checksum)
                except OSError as exc:
                    raise BufferIOError(tmp, "file", "a writable demonstration file", exc) from exc
                digest = sha256_file(tmp)
            h, w = demo.image_size
            entry = DemoEntry(
                name,
                final.name,
                demo.object_id,
                demo.object_class,
                demo.task,
                demo.split,
                demo.num_observations,
                h,
                w,
                digest,
            )
            write_manifest(self.path, [*entries, entry])
        # what other processes appended is taken on trust from the manifest (checked on open)
        invalid_files = {f for f, _ in self.invalid}
        self._entries = [e for e in entries if e.file not in invalid_files] + [entry]
        self.ignored = [f for f in self.ignored if f != final.name]
        return name

    # ---- features ----
    def feature_keys(self) -> list[str]:
        return list_feature_keys(self.path)

    def write_features(self, encoder: str, weights_hash: str, feats: Features) -> str:
        """Adds (or replaces) demos' features of one encoder; returns the feature key."""
        key = feature_key(encoder, weights_hash)
        num_obs = {e.name: e.num_observations for e in self._entries}
        dim = check_features(f"<features {key}>", feats, num_obs)
        path = feature_path(self.path, encoder, weights_hash)
        with buffer_lock(self.path):
            merged: Features = {}
            if path.exists():
                attrs, merged = read_feature_file(path, weights_hash)
                if feats and attrs[C.FEAT_ATTR_DIM] != dim:
                    raise InvalidValueError(path, C.FEAT_ATTR_DIM, str(attrs[C.FEAT_ATTR_DIM]), dim)
                dim = attrs[C.FEAT_ATTR_DIM]
            merged.update(feats)
            if not merged:
                raise InvalidValueError(
                    f"<features {key}>", "feats", "at least one demonstration", "none"
                )
            write_feature_file(path, encoder, weights_hash, dim, merged)
        return key

    def read_features(self, encoder: str, weights_hash: str) -> Features:
        """Features of the buffer's demos (demos not in the buffer, e.g. skipped ones, are left out)."""
        path = feature_path(self.path, encoder, weights_hash)
        if not path.exists():
            raise BufferNotFoundError(
                path,
                "features",
                f"one of the feature keys {self.feature_keys()}",
                repr(feature_key(encoder, weights_hash)),
            )
        _, feats = read_feature_file(path, weights_hash)
        names = set(self.names())
        return {n: v for n, v in feats.items() if n in names}

    def frame_feature_keys(self) -> list[str]:
        return list_feature_keys(self.path, frames=True)

    def write_frame_features(
        self,
        encoder: str,
        weights_hash: str,
        feats: FrameFeatures,
        approach: FrameFeatures | None = None,
    ) -> str:
        """Adds (or replaces) demos' frame features ({demo: f32[T, D]}) and, for demos with an
        approach, its frames' ({demo: f32[A, D]}, demos in `feats` only); returns the key."""
        key = feature_key(encoder, weights_hash)
        approach = approach or {}
        src = f"<frame features {key}>"
        for name in approach:
            if name not in feats:
                raise InvalidValueError(
                    src,
                    f"{name}/{C.FEAT_APPROACH}",
                    "the frames' features of the demo beside it",
                    "none",
                )
        num_steps, num_approach = {}, {}
        for name in feats:
            path = self.path / self.entry(name).file
            hd = read_demo_header(path)
            if not hd.has_frames:
                raise InvalidValueError(
                    path,
                    C.TRAJ_RGB,
                    "recorded frames to describe (a demonstration recorded with them)",
                    "none",
                )
            if name in approach and not hd.num_approach_steps:
                raise InvalidValueError(
                    path,
                    C.APPROACH_RGB,
                    "an approach to describe (a demonstration recorded with one)",
                    "none",
                )
            num_steps[name] = hd.num_steps
            num_approach[name] = hd.num_approach_steps
        dim = check_frame_features(src, feats, num_steps)
        if approach:
            adim = check_frame_features(src, approach, num_approach, C.FEAT_APPROACH)
            if feats and adim != dim:
                raise ShapeError(src, C.FEAT_APPROACH, f"D = {dim} (the frames')", adim)
        path = frame_feature_path(self.path, encoder, weights_hash)
        with buffer_lock(self.path):
            merged: FrameFeatures = {}
            merged_approach: FrameFeatures = {}
            if path.exists():
                attrs, merged = read_feature_file(
                    path, weights_hash, frames=True, approach=merged_approach
                )
                if feats and attrs[C.FEAT_ATTR_DIM] != dim:
                    raise InvalidValueError(path, C.FEAT_ATTR_DIM, str(attrs[C.FEAT_ATTR_DIM]), dim)
                dim = attrs[C.FEAT_ATTR_DIM]
            for name in feats:  # a demo's features are replaced whole
                merged_approach.pop(name, None)
            merged.update(feats)
            merged_approach.update(approach)
            if not merged:
                raise InvalidValueError(src, "feats", "at least one demonstration", "none")
            write_feature_file(
                path, encoder, weights_hash, dim, merged, frames=True, approach=merged_approach
            )
        return key

    def read_frame_features(
        self, encoder: str, weights_hash: str, segment: str = "trajectory"
    ) -> FrameFeatures:
        """Frame features of the buffer's demos, the buffer's order: segment "trajectory"
        {demo: f32[T, D]} (every demo), "approach" {demo: f32[A, D]} (demos with approach
        features), "all" {demo: f32[A + T, D]} (the approach's rows first, as load_frames)."""
        if segment not in SEGMENTS:
            raise ValueError(f"segment: expected one of {SEGMENTS}, got {segment!r}")
        path = frame_feature_path(self.path, encoder, weights_hash)
        if not path.exists():
            raise BufferNotFoundError(
                path,
                "frame features",
                f"one of the frame feature keys {self.frame_feature_keys()} (extract-features "
                "writes them for demonstrations with frames)",
                repr(feature_key(encoder, weights_hash)),
            )
        approach: FrameFeatures = {}
        _, feats = read_feature_file(path, weights_hash, frames=True, approach=approach)
        names = [n for n in self.names() if n in feats]
        if segment == "trajectory":
            return {n: feats[n] for n in names}
        if segment == "approach":
            return {n: approach[n] for n in names if n in approach}
        return {
            n: np.concatenate([approach[n], feats[n]]) if n in approach else feats[n] for n in names
        }

    def __repr__(self) -> str:
        return f"MemoryBuffer({str(self.path)!r}, {len(self)} demonstrations, features={self.feature_keys()})"
