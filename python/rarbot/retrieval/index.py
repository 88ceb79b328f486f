"""Cosine-similarity retrieval over every stored observation feature o_{i,d} (and, optionally,
the bottlenecks): argmax -> demonstration, top-k with scores, optional per-demonstration
aggregation (max / mean). An index knows the encoder name and weights hash its features came
from and refuses queries from anything else: features of two encoders are never mixed."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


class FeatureMismatchError(ValueError):
    """Features from another encoder or weights hash than the index was built with."""


@dataclass(frozen=True)
class Hit:
    demo: str  # demonstration name
    demo_index: int
    obs_index: int  # index of the observation inside the demo; -1 for the bottleneck
    score: float  # cosine similarity in [-1, 1]


class FeatureIndex:
    def __init__(
        self,
        encoder: str,
        weights_hash: str,
        features: Mapping[str, tuple[np.ndarray, np.ndarray]],
        include_bottlenecks: bool = True,
    ):
        if not features:
            raise ValueError(f"no features for encoder {encoder!r}: the buffer is empty")
        self.encoder = encoder
        self.weights_hash = weights_hash
        self.demo_names = list(features)
        rows, row_demo, row_obs = [], [], []
        for d, name in enumerate(self.demo_names):
            obs, bottleneck = features[name]
            obs = np.asarray(obs, np.float32).reshape(-1, np.asarray(bottleneck).shape[-1])
            rows.append(obs)
            row_demo += [d] * len(obs)
            row_obs += list(range(len(obs)))
            if include_bottlenecks:
                rows.append(np.asarray(bottleneck, np.float32)[None])
                row_demo.append(d)
                row_obs.append(-1)
        feats = np.concatenate(rows, 0)
        self.dim = feats.shape[1]
        norms = np.linalg.norm(feats, axis=1, keepdims=True)
        self.features = feats / np.maximum(norms, 1e-12)  # cosine even if stored unnormalised
        self.row_demo = np.asarray(row_demo, np.int64)
        self.row_obs = np.asarray(row_obs, np.int64)

    @classmethod
    def from_buffer(cls, buffer, encoder: str, weights_hash: str, include_bottlenecks: bool = True):
        feats = buffer.read_features(encoder, weights_hash)
        if not isinstance(feats, Mapping):  # a FeatureSet-like object (C++ row layout)
            dim = int(feats.dim)
            obs = np.asarray(feats.obs, np.float32).reshape(-1, dim)
            rd = np.asarray(feats.row_demo)
            bn = np.asarray(feats.bottleneck, np.float32).reshape(-1, dim)
            feats = {n: (obs[rd == i], bn[i]) for i, n in enumerate(feats.demo_names)}
        return cls(encoder, weights_hash, feats, include_bottlenecks)

    def __len__(self) -> int:
        return len(self.row_demo)

    def check(self, encoder: str, weights_hash: str) -> None:
        if encoder != self.encoder or weights_hash != self.weights_hash:
            raise FeatureMismatchError(
                f"query features from encoder {encoder!r} (weights {weights_hash[:12]}) but the index "
                f"holds {self.encoder!r} (weights {self.weights_hash[:12]}): extract the buffer's "
                f"features with the same encoder and weights"
            )

    def similarities(self, query: np.ndarray, encoder: str, weights_hash: str) -> np.ndarray:
        """[Q, N] cosine similarity of each query with every stored feature."""
        self.check(encoder, weights_hash)
        q = np.asarray(query, np.float32)
        q = q[None] if q.ndim == 1 else q
        if q.shape[1] != self.dim:
            raise FeatureMismatchError(
                f"query features have dim {q.shape[1]}, the index {self.dim}"
            )
        q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
        return q @ self.features.T

    def retrieve(self, query: np.ndarray, encoder: str, weights_hash: str) -> list[Hit]:
        """argmax over all stored features, one hit per query (the paper's retrieval)."""
        return [h[0] for h in self.topk(query, encoder, weights_hash, k=1)]

    def topk(
        self,
        query: np.ndarray,
        encoder: str,
        weights_hash: str,
        k: int = 5,
        aggregate: str | None = None,
    ) -> list[list[Hit]]:
        """Top-k per query. aggregate=None ranks observations; "max"/"mean" ranks demonstrations
        by the max / mean similarity over their stored features (obs_index is then the best row)."""
        sims = self.similarities(query, encoder, weights_hash)
        out = []
        for s in sims:
            if aggregate is None:
                order = np.argsort(-s, kind="stable")[:k]
                out.append(
                    [
                        Hit(
                            self.demo_names[self.row_demo[r]],
                            int(self.row_demo[r]),
                            int(self.row_obs[r]),
                            float(s[r]),
                        )
                        for r in order
                    ]
                )
                continue
            if aggregate not in ("max", "mean"):
                raise ValueError(f"aggregate: expected None, 'max' or 'mean', got {aggregate!r}")
            n = len(self.demo_names)
            if aggregate == "max":
                per = np.full(n, -np.inf)
                np.maximum.at(per, self.row_demo, s)
            else:
                per = np.bincount(self.row_demo, weights=s, minlength=n) / np.bincount(
                    self.row_demo, minlength=n
                )
            hits = []
            for d in np.argsort(-per, kind="stable")[:k]:
                rows = np.nonzero(self.row_demo == d)[0]
                best = rows[np.argmax(s[rows])]
                hits.append(Hit(self.demo_names[d], int(d), int(self.row_obs[best]), float(per[d])))
            out.append(hits)
        return out
