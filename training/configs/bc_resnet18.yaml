# BC with the paper's backbone (Sec. IV-A, docs/baselines.md): the RGB through a frozen pretrained
# ResNet (the aligner's rarbot.align.backbones; torchvision weights via --weights PATH, random
# features with weights_random: true in the manifest when none are on disk), the depth pooled and
# concatenated, scaled to the features' range, an MLP to twist + gripper (rarbot train-bc).
name: bc_resnet18
image_size: 128
backbone: resnet18-frozen
weights: null           # torchvision resnet18 state dict (resnet18-f37072fd.pth), or --weights
feature_pool: 2         # the last feature map (4 x 4 at 128 px) average-pooled to 2 x 2
depth_size: 16          # the depth pooled to 16 x 16, concatenated to the 2048 features
hidden: 256
steps: 2000
batch_size: 64
lr: 0.001
weight_decay: 0.0001
gripper_weight: 1.0
val_fraction: 0.1
segment: auto           # approach + trajectory when the buffer has the approach frames
seed: 0
