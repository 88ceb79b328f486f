"""Built-in encoders; importing this package registers them (rarbot.retrieval.registry)."""

from rarbot.retrieval.encoders import clip, contrastive, dino, handcrafted, resnet  # noqa: F401
