"""Offline feature extraction over a memory buffer: every alignment observation o_{i,d} and
every bottleneck of every demonstration, batched, stored in the buffer under the encoder's
name and weights hash (MemoryBuffer.write_features)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import torch
from tqdm import tqdm

from rarbot.buffer import feature_key
from rarbot.retrieval.registry import Encoder


def demo_images(buffer, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(obs_rgb [I,H,W,3] u8, obs_depth [I,H,W] f32, bottleneck_rgb [H,W,3], bottleneck_depth [H,W])."""
    demo = buffer.load(name)
    return demo.obs_rgb, demo.obs_depth, demo.bottleneck_rgb, demo.bottleneck_depth


def entry_name(entry) -> str:
    return entry.name


@torch.no_grad()
def encode_batched(
    encoder: Encoder, rgb: np.ndarray, depth: np.ndarray, batch_size: int = 32
) -> np.ndarray:
    out = []
    for i in range(0, len(rgb), batch_size):
        out.append(encoder.encode(rgb[i : i + batch_size], depth[i : i + batch_size]).numpy())
    return np.concatenate(out, 0) if out else np.zeros((0, encoder.dim), np.float32)


def compute_features(
    buffer,
    encoder: Encoder,
    names: Iterable[str] | None = None,
    batch_size: int = 32,
    progress: bool = True,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{demo name: (obs [I,D] f32, bottleneck [D] f32)} for every (or the named) demonstration."""
    names = [entry_name(e) for e in buffer.entries] if names is None else list(names)
    feats: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name in tqdm(names, desc=f"features {encoder.name}", unit="demo", disable=not progress):
        bottleneck = buffer.load(name, observations=False)
        b = encode_batched(
            encoder, bottleneck.bottleneck_rgb[None], bottleneck.bottleneck_depth[None], 1
        )
        obs = [
            encode_batched(encoder, batch.rgb, batch.depth, batch_size)
            for batch in buffer.iter_observations(name, batch=batch_size)
        ]
        obs = np.concatenate(obs, 0) if obs else np.zeros((0, encoder.dim), np.float32)
        feats[name] = (obs.astype(np.float32), b[0].astype(np.float32))
    return feats


def extract_features(
    buffer, encoder: Encoder, batch_size: int = 32, progress: bool = True, overwrite: bool = False
) -> str:
    """Extracts and stores the features of `encoder` in `buffer`; returns the feature key.
    Where the buffer already holds features for this encoder + weights hash, only the demos they
    lack (appended since) are extracted: the runtime refuses a buffer with demos it could never
    retrieve. overwrite=True extracts every demo again."""
    names = None
    if not overwrite and has_features(buffer, encoder.name, encoder.weights_hash):
        have = set(buffer.read_features(encoder.name, encoder.weights_hash))
        names = [n for n in (entry_name(e) for e in buffer.entries) if n not in have]
        if not names:
            return feature_key(encoder.name, encoder.weights_hash)
    feats = compute_features(buffer, encoder, names, batch_size=batch_size, progress=progress)
    buffer.write_features(encoder.name, encoder.weights_hash, feats)
    return feature_key(encoder.name, encoder.weights_hash)


def has_features(buffer, encoder: str, weights_hash: str) -> bool:
    return feature_key(encoder, weights_hash) in set(buffer.feature_keys())


def compute_frame_features(
    buffer,
    encoder: Encoder,
    names: Iterable[str] | None = None,
    batch_size: int = 32,
    progress: bool = True,
    approach: dict[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """{demo name: frames [T, D] f32}: the encoder over every frame of every (or the named)
    demonstration recorded with frames (VINN's memory); demos without frames are left out.
    With `approach` (a dict), the features of the approach's frames [A, D] of the demos that
    recorded one go there."""
    names = [entry_name(e) for e in buffer.entries] if names is None else list(names)
    names = [n for n in names if buffer.has_frames(n)]
    feats: dict[str, np.ndarray] = {}
    for name in tqdm(
        names, desc=f"frame features {encoder.name}", unit="demo", disable=not progress
    ):
        # the approach (when recorded) and the trajectory in one pass, split after encoding
        frames = buffer.load_frames(name, "all" if approach is not None else "trajectory")
        f = encode_batched(encoder, frames.rgb, frames.depth, batch_size).astype(np.float32)
        a = frames.approach_steps
        if approach is not None and a:
            approach[name] = np.ascontiguousarray(f[:a])
        feats[name] = np.ascontiguousarray(f[a:])
    return feats


def extract_frame_features(
    buffer, encoder: Encoder, batch_size: int = 32, progress: bool = True, overwrite: bool = False
) -> str | None:
    """Stores the features of the demonstrations' frames in `buffer` (a set of its own beside the
    observation features): `frames` [T, D] per demo and, for a demo with an approach,
    `approach` [A, D] beside it. Returns the key, or None when no demonstration has frames.
    Demos whose frames (and approach) the stored set already describes are skipped unless
    overwrite."""
    names = None
    key = feature_key(encoder.name, encoder.weights_hash)
    if not overwrite and key in set(buffer.frame_feature_keys()):
        have = set(buffer.read_frame_features(encoder.name, encoder.weights_hash))
        have_approach = set(
            buffer.read_frame_features(encoder.name, encoder.weights_hash, segment="approach")
        )
        names = [
            n
            for n in (entry_name(e) for e in buffer.entries)
            if n not in have or (n not in have_approach and buffer.has_approach(n))
        ]
    approach: dict[str, np.ndarray] = {}
    feats = compute_frame_features(
        buffer, encoder, names, batch_size=batch_size, progress=progress, approach=approach
    )
    if feats:
        buffer.write_frame_features(encoder.name, encoder.weights_hash, feats, approach=approach)
    return key if feats or key in set(buffer.frame_feature_keys()) else None
