"""rarbot.retrieval: which demonstration does the live observation resemble (paper Sec. III-C-3).

- registry: encoders by name (`@register_encoder`), `build_encoder(name, weights, tiny)`
- encoders/: DINO ViT-S/16, ViT-S/8, ViT-B/16, DINOv2 ViT-S/14, CLIP ViT-B/32, R3M and ImageNet
  ResNet-50, a hand-crafted colour/shape floor, a contrastive RGB-D CNN trained on the buffer
- features: offline extraction into the buffer; index: cosine retrieval over every o_{i,d}
- evaluate: retrieval accuracy (Fig. 5); export: TorchScript + manifest for the C++ runtime
- train: self-supervised InfoNCE training (synthetic buffers for tests and the notebook:
  rarbot.testing.retrieval_scenes)
"""
