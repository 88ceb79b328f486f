# The compact RGB-D CNN (align_demo.yaml's recipe) with the full 15-minute budget, camera turns
# and the reversal: the network of docs/alignment.md's figures, and what was measured on it there.
name: align_compact
image_size: 128
model:
  backbone: compact-cnn
  input_size: 64  # pooled inside the model; the exported contract still takes 128 px
  compact_channels: [32, 64, 128, 128]
  hidden: [256]
  dropout: 0.1
  fine_radius_m: 0.05  # the fine head: labels within 5 cm ...
  fine_switch_m: 0.03  # ... used when the coarse prediction is within 3 cm
  reverse_average: true  # cancels the bias for two views of one pose
augment:
  enabled: true
  background_swap: 0.5  # the table is world-fixed: without it the network servos on it
  camera_turn: 0.5  # close-ups at any yaw error (a mug ended with its handle wrong)
  recolour: 0.5  # one paint per training class: without it the network learns the paint
  max_shift_px: 0
data:
  goal_swap_fraction: 0.3  # pairs down to 0 mm (collected ones start at ~12 mm)
train:
  epochs: 40
  batch_size: 64
  lr: 0.001
  patience: 100
  time_budget_s: 840  # cosine LR over the wall clock: 40 epochs end first here
