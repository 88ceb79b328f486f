# A compact CNN trained from scratch on goal + live RGB-D stacked (8 channels).
name: align_compact
image_size: 128
model:
  backbone: compact-cnn
  compact_channels: [32, 64, 96, 128, 128]
  hidden: [256]
  dropout: 0.1
augment:
  enabled: true
train:
  epochs: 40
  batch_size: 64
  lr: 0.001
  patience: 8
