"""Frozen-backbone features, computed once per observation and cached on disk.

Cache layout: <cache_dir>/<key>/<demo name>-<demo sha256[:12]>.npz with arrays goal [F] and obs
[I, F]; <key> names the backbone, its weights hash, pooling, depth size and image size, so a
change of any of them never reuses stale features. In-memory demos (no sha256) are not cached.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rarbot.align.dataset import AlignDemo


def cache_key(
    backbone: str,
    weights_hash: str,
    feature_pool: int,
    depth_size: int,
    image_size: int,
    mask_table: float | None = None,
) -> str:
    """mask_table: the table quantile when the table is masked before encoding, else None."""
    mask = "" if mask_table is None else f"_m{mask_table:g}"
    return f"{backbone}@{weights_hash}_p{feature_pool}_d{depth_size}_s{image_size}{mask}"


@torch.no_grad()
def encode_images(
    encoder: torch.nn.Module, rgb: np.ndarray, depth: np.ndarray, batch: int
) -> np.ndarray:
    out = []
    for s in range(0, len(rgb), batch):
        out.append(
            encoder(
                torch.from_numpy(np.ascontiguousarray(rgb[s : s + batch])),
                torch.from_numpy(np.ascontiguousarray(depth[s : s + batch])),
            ).numpy()
        )
    return np.concatenate(out, 0).astype(np.float32)


def demo_features(
    encoder: torch.nn.Module,
    demos: list[AlignDemo],
    cache_dir: Path | None,
    key: str,
    batch: int = 64,
    progress: bool = True,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(goal feature [F], observation features [I, F])] per demo, from the cache when present."""
    encoder.eval()
    result = []
    hits = 0
    bar = tqdm(demos, desc="backbone features", disable=not progress, leave=False)
    for d in bar:
        file = None
        if cache_dir is not None and d.sha256:
            file = Path(cache_dir) / key / f"{d.name}-{d.sha256[:12]}.npz"
            if file.is_file():
                with np.load(file) as z:
                    if z["obs"].shape[0] == len(d.labels):
                        result.append((z["goal"], z["obs"]))
                        hits += 1
                        continue
        goal = encode_images(encoder, d.goal_rgb[None], d.goal_depth[None], 1)[0]
        obs = encode_images(encoder, d.obs_rgb, d.obs_depth, batch)
        if file is not None:
            file.parent.mkdir(parents=True, exist_ok=True)
            tmp = file.with_suffix(".tmp.npz")
            np.savez(tmp, goal=goal, obs=obs)
            tmp.replace(file)
        result.append((goal, obs))
    bar.close()
    return result
