# Frozen ResNet-18 (torchvision weights via --weights PATH): a faster variant of the paper's setting.
name: align_resnet18
image_size: 128
model:
  backbone: resnet18-frozen
  feature_pool: 4
  depth_size: 16
  hidden: [512, 256]
train:
  epochs: 80
  batch_size: 128
  lr: 0.001
  patience: 12
