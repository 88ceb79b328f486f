# rarbot experiment retrieval-backbones --config this: Fig. 5 at full size with the encoders
# whose weights need no download (the hand-crafted colour_shape and the PyPI wheel's ImageNet
# EfficientNet-Lite0). The paper's four run random-initialised without their official weights
# and measure nothing there; retrieval_backbones.yaml lists them for a connected machine.
name: retrieval-backbones
train_objects: split:train
test_objects: split:intra
observations: 1000
query_observations: 100
seeds: [0]
encoders: [colour_shape, imagenet_effnet_lite0]
workers: 2
