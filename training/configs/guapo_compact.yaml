# BC-GUAPO (paper Sec. IV-A; rarbot train-guapo, docs/baselines.md): the coarse aligner without a
# goal (live observation -> d^E to the bottleneck) on the same autonomous observations as the
# method's aligner, then a last-inch BC policy on the trajectory frames (from b^W on).
name: guapo_compact
align:
  # align_demo.yaml's recipe with goal_conditioned false, minus what needs a goal image:
  # goal swap (its pairs' goal is not the bottleneck) and reversed pairs are refused without one
  image_size: 128
  model:
    backbone: compact-cnn
    goal_conditioned: false
    input_size: 64  # pooled inside the model; the exported contract still takes 128 px
    compact_channels: [32, 64, 128, 128]
    hidden: [256]
    dropout: 0.1
    fine_radius_m: 0.05  # the fine head: labels within 5 cm ...
    fine_switch_m: 0.03  # ... used when the coarse prediction is within 3 cm
  augment:
    enabled: true
    background_swap: 0.5  # the table is world-fixed: without it the network servos on it
    recolour: 0.5  # without it the network learns the paint
    max_shift_px: 0
  data:
    goal_swap_fraction: 0.0  # needs a goal input
  train:
    epochs: 12
    batch_size: 64
    lr: 0.001
    patience: 100
    time_budget_s: 270  # cosine LR over the wall clock, as align_demo.yaml
policy:
  # bc_compact.yaml's network on the trajectory frames only (the last inch)
  image_size: 128
  input_size: 64
  channels: [32, 64, 96, 128]
  hidden: 256
  steps: 2000
  batch_size: 64
  lr: 0.001
  weight_decay: 0.0001
  gripper_weight: 1.0
  val_fraction: 0.1
  segment: trajectory
  seed: 0
