"""Checkpoint bundle (robomimic style): weights + config + normalisation stats + provenance."""

from __future__ import annotations

import warnings
from pathlib import Path

import torch

from rarbot.align.config import AlignConfig
from rarbot.align.model import build_network

CHECKPOINT_FORMAT = "rarbot.align.checkpoint"
CHECKPOINT_NAME = "checkpoint.pt"
OPTIONAL_BUFFERS = ("fine_mean", "fine_std", "camera_xy")


def save_checkpoint(
    path: Path, net: torch.nn.Module, cfg: AlignConfig, info: dict, label_stats: dict, metrics: dict
) -> None:
    torch.save(
        {
            "format": CHECKPOINT_FORMAT,
            "config": cfg.to_dict(),
            "config_hash": cfg.hash(),
            "state_dict": net.state_dict(),
            "info": info,
            "label_stats": label_stats,
            "metrics": metrics,
        },
        path,
    )


def load_checkpoint(path: str | Path) -> tuple[torch.nn.Module, AlignConfig, dict]:
    """-> (network in eval mode, config, the raw bundle). The backbone weights come from the
    bundle, so the original weights file need not exist any more."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    try:
        bundle = torch.load(path, map_location="cpu", weights_only=False)
    except (OSError, RuntimeError) as e:
        raise OSError(f"{path}: cannot read the alignment checkpoint: {e}") from e
    if not isinstance(bundle, dict) or bundle.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: field 'format': expected {CHECKPOINT_FORMAT!r}")
    cfg = AlignConfig.from_dict(bundle["config"])
    cfg.model.weights = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # weights are restored from the bundle just below
        net, _ = build_network(cfg, skip_weights=True)
    missing, unexpected = net.load_state_dict(bundle["state_dict"], strict=False)
    # checkpoints from before the coarse + fine option have no fine statistics, from before
    # camera_frame no camera offset (unused there)
    missing = [k for k in missing if k not in OPTIONAL_BUFFERS]
    if missing or unexpected:
        raise ValueError(
            f"{path}: field 'state_dict': does not match the configured network "
            f"(missing {missing[:5]}, unexpected {list(unexpected)[:5]})"
        )
    net.eval()
    return net, cfg, bundle
