"""A hand-crafted floor that needs no weights: colour and shape statistics of the object.

The table is the far plane of the wrist view: pixels more than 1 cm above the 90th depth
percentile are "object". Features (each block L1-normalised, square-rooted (Hellinger), then
concatenated and L2-normalised by Encoder):
  - joint RGB histogram of object pixels, 4x4x4 bins (64)
  - histogram of object height above the table, 0-30 cm in 12 bins (12)
  - object area fraction and the eigenvalue ratio of its pixel covariance (elongation) (2)
All rotation-invariant in the image plane, so observations of one object at different yaw agree."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from rarbot.retrieval.registry import Encoder, register_encoder

COLOUR_BINS = 4
HEIGHT_BINS = 12
HEIGHT_MAX_M = 0.30
OBJECT_MIN_HEIGHT_M = 0.01
TABLE_QUANTILE = 0.9


class ColourShapeStats(nn.Module):
    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        b, h, w = depth.shape[0], depth.shape[1], depth.shape[2]
        d = depth.reshape(b, h * w)
        valid = torch.isfinite(d) & (d > 0)
        d = torch.where(valid, d, torch.zeros_like(d))
        table = torch.quantile(d, TABLE_QUANTILE, dim=1, keepdim=True)
        height = (table - d).clamp(min=0.0)
        mask = ((height > OBJECT_MIN_HEIGHT_M) & valid).float()  # [B, N]
        area = mask.sum(dim=1, keepdim=True)
        # joint colour histogram over object pixels
        q = (rgb.reshape(b, h * w, 3).long() * COLOUR_BINS) // 256
        idx = (q[..., 0] * COLOUR_BINS + q[..., 1]) * COLOUR_BINS + q[..., 2]
        colour = torch.zeros(b, COLOUR_BINS**3, dtype=torch.float32, device=rgb.device)
        colour = colour.scatter_add(1, idx, mask)
        # object height histogram
        hb = (height / HEIGHT_MAX_M * HEIGHT_BINS).long().clamp(0, HEIGHT_BINS - 1)
        heights = torch.zeros(b, HEIGHT_BINS, dtype=torch.float32, device=rgb.device)
        heights = heights.scatter_add(1, hb, mask)
        # area and elongation from the second moments of the mask
        ys = (
            torch.arange(h, dtype=torch.float32, device=rgb.device)
            .view(h, 1)
            .expand(h, w)
            .reshape(1, h * w)
        )
        xs = (
            torch.arange(w, dtype=torch.float32, device=rgb.device)
            .view(1, w)
            .expand(h, w)
            .reshape(1, h * w)
        )
        n = area.clamp(min=1.0)
        my = (mask * ys).sum(1, keepdim=True) / n
        mx = (mask * xs).sum(1, keepdim=True) / n
        syy = (mask * (ys - my) ** 2).sum(1) / n.squeeze(1)
        sxx = (mask * (xs - mx) ** 2).sum(1) / n.squeeze(1)
        sxy = (mask * (ys - my) * (xs - mx)).sum(1) / n.squeeze(1)
        tr = sxx + syy
        disc = torch.sqrt(((sxx - syy) ** 2 + 4 * sxy**2).clamp(min=0.0))
        l1 = (tr + disc) / 2
        l2 = (tr - disc) / 2
        elong = l2.clamp(min=0.0) / l1.clamp(min=1e-6)
        shape = torch.stack([area.squeeze(1) / float(h * w), elong], dim=1)

        def hell(x: torch.Tensor) -> torch.Tensor:
            return torch.sqrt(x / x.sum(dim=1, keepdim=True).clamp(min=1e-6))

        return torch.cat([hell(colour), hell(heights), torch.sqrt(shape)], dim=1)


DIM = COLOUR_BINS**3 + HEIGHT_BINS + 2


@register_encoder(
    "colour_shape",
    "hand-crafted colour histogram + depth-shape statistics (no weights)",
    needs_weights=False,
)
def colour_shape(weights: Path | None = None, tiny: bool = False) -> Encoder:
    if weights is not None:
        raise ValueError("encoder 'colour_shape' has no weights")
    import hashlib

    cfg = f"colour_shape:v1:{COLOUR_BINS}:{HEIGHT_BINS}:{HEIGHT_MAX_M}:{OBJECT_MIN_HEIGHT_M}:{TABLE_QUANTILE}"
    return Encoder(
        ColourShapeStats(), "colour_shape", hashlib.sha256(cfg.encode()).hexdigest(), DIM
    )
