# `make demo-quick` (3 objects x 300 observations, about a minute): the recipe of align_demo.yaml: the compact
# RGB-D CNN with early fusion of live + goal, trained from scratch (the frozen ImageNet backbones
# need downloaded weights, except efficientnet-lite0, and their cached features cannot be
# background-augmented).
# - input pooled to 64 px inside the model (the exported contract still takes 128 px images);
# - background swap: the table is world-fixed during collection, so without it the network
#   servos on the table texture instead of the object (rotation error ~100 degrees in closed loop);
# - goal swap: pairs of nearby observations down to 0 mm (collected pairs start at ~12 mm);
# - coarse + fine heads: the fine head (labels within 5 cm, normalised to that range) is used
#   when the coarse prediction is within 3 cm, where Algorithm 2 decides success (5 mm);
# - cosine LR over a wall-clock budget: the epochs end by time_budget_s whatever the load, so
#   the epochs take at most 40 s here.
name: align_demo_quick
image_size: 128
model:
  backbone: compact-cnn
  input_size: 64
  compact_channels: [32, 64, 128, 128]
  hidden: [256]
  dropout: 0.1
  fine_radius_m: 0.05
  fine_switch_m: 0.03
augment:
  enabled: true
  background_swap: 0.5
  recolour: 0.5
  max_shift_px: 0
data:
  goal_swap_fraction: 0.3
train:
  epochs: 6
  batch_size: 64
  lr: 0.001
  patience: 100
  time_budget_s: 40
