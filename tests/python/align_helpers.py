"""Shared helpers of the alignment tests."""

from rarbot.align.config import AlignConfig

SIZE = 32


def tiny(backbone: str, **model) -> AlignConfig:
    """A 32 px alignment config with the smallest network of the backbone (model keys override)."""
    return AlignConfig.from_dict(
        {
            "image_size": SIZE,
            "model": {
                "backbone": backbone,
                "hidden": [16],
                "compact_channels": [8, 8],
                "feature_pool": 1,
                "depth_size": 4,
                **model,
            },
        }
    )
