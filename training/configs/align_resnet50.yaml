# The paper's alignment network (Sec. III-C-2): frozen ImageNet ResNet-50 on RGB (live + goal),
# depth downsampled, MLP head. Weights: `rarbot weights fetch imagenet_rn50` (used automatically
# when present) or --weights PATH; without them the features are random (warned, recorded).
name: align_resnet50
image_size: 128
model:
  backbone: resnet50-frozen
  feature_pool: 2
  depth_size: 16
  hidden: [512, 256]
  dropout: 0.1
data:
  train_splits: [train]
  heldout_object_splits: [intra]
  heldout_pose_fraction: 0.1
train:
  epochs: 80
  batch_size: 128
  lr: 0.001
  patience: 12
  seed: 0
  num_threads: 2
