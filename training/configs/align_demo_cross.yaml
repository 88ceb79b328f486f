# The alignment network `make demo` trains and deploys (10 objects x 1,000 observations): the
# compact RGB-D CNN from scratch; why each setting, and what was measured: docs/alignment.md.
name: align_demo_cross
image_size: 128
model:
  backbone: compact-cnn
  input_size: 64  # pooled inside the model; the exported contract still takes 128 px
  compact_channels: [32, 64, 128, 128]
  hidden: [256]
  dropout: 0.1
  # no reverse_average: deployed, the unseen object would land in the goal slot
  fine_radius_m: 0.05  # the fine head: labels within 5 cm ...
  fine_switch_m: 0.03  # ... used when the coarse prediction is within 3 cm
augment:
  enabled: true
  background_swap: 0.5  # the table is world-fixed: without it the network servos on it
  # no camera_turn: in 12 epochs it costs more than it gives
  recolour: 0.5  # one paint per training class: without it the network learns the paint
  max_shift_px: 0
data:
  goal_swap_fraction: 0.3  # pairs down to 0 mm (collected ones start at ~12 mm)
  cross_object_goal_fraction: 0.25  # goals of another training object of the task (unseen objects)
train:
  epochs: 12
  batch_size: 64
  lr: 0.001
  patience: 100
  time_budget_s: 270  # cosine LR over the wall clock: train-align fits 8 minutes
