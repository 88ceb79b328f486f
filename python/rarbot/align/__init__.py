"""rarbot.align: the alignment network f_theta(o_live, o_b) -> d^E (paper Sec. III-C-2, Algorithm 2).

    rarbot train-align --buffer B --config training/configs/align_resnet50.yaml --out models/align_resnet50
    rarbot export-align --checkpoint models/align_resnet50 --out models/align_resnet50

Modules: config (typed YAML config), dataset (pairs, splits, label normalisation), backbones
(frozen ResNet-50/18 from torchvision-format files, EfficientNet-Lite0 from its PyPI wheel),
model (the networks, TorchScript-ready), features_cache, train, checkpoint, export (TorchScript +
manifest.json), evaluate (closed-loop Algorithm 2). Toy data and the C++ parity fixtures are
test helpers, in rarbot.testing (align_scenes, parity_fixtures). The C++ side is
rarbot::AlignmentModel (cpp/include/rarbot/models/alignment_model.h).
"""
