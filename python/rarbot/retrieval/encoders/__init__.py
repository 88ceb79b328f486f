"""Built-in encoders; importing this package registers them (rarbot.retrieval.registry)."""

from rarbot.retrieval.encoders import (  # noqa: F401
    clip,
    contrastive,
    dino,
    efficientnet,
    handcrafted,
    resnet,
)
