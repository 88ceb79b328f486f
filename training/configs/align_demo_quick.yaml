# The alignment network trained by `make demo`: the compact RGB-D CNN (the only backbone that
# learns real features offline; the frozen ImageNet backbones need downloaded weights), sized
# so that training on 10 objects x 1,000 observations fits a 2-core CPU in about a minute (make demo-quick).
name: align_demo_quick
image_size: 128
model:
  backbone: compact-cnn
  compact_channels: [32, 64, 96, 128, 128]
  hidden: [256]
  dropout: 0.1
augment:
  enabled: true
train:
  epochs: 3
  batch_size: 64
  lr: 0.001
  patience: 3
