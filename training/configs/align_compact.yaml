# The compact RGB-D CNN with the full 15-minute budget of issue #4 (same recipe as align_demo.yaml):
# RGB-D CNN with early fusion of live + goal, trained from scratch (the frozen ImageNet backbones
# need downloaded weights, except efficientnet-lite0, and their cached features cannot be
# background-augmented).
# - input pooled to 64 px inside the model (the exported contract still takes 128 px images);
# - background swap: the table is world-fixed during collection, so without it the network
#   servos on the table texture instead of the object (rotation error ~100 degrees in closed loop);
# - goal swap: pairs of nearby observations down to 0 mm (collected pairs start at ~12 mm);
# - camera turn: half the live images turned about the optical axis, relabelled exactly (no
#   close-up view showed the object far from its bottleneck yaw, so a mug ended with its handle
#   on the wrong side);
# - recolour: half the pairs get one random colour map (channel permutation and gains) on the
#   object pixels of live and goal alike. Each training class has one object, painted one way,
#   so the network had learned the paint: intra-class success in closed loop 0.23 without,
#   0.56 with (eval-align, 75 trials); held-out-object open-loop median 39 mm / 16 deg -> 17 mm / 4 deg;
# - no lateral stretch (augment.lateral_scale, exact, checked against renders): measured with and
#   without recolour, it gave no gain (intra 0.21 alone, 0.44 with recolour);
# - reverse_average: the exported module runs each pair both ways and returns the halfway
#   transform between f(live, goal) and f(goal, live)^-1. That is exactly antisymmetric, so the
#   bias a network has for two views of one pose cancels. Closed loop (eval-align), the same
#   weights without and with it: 0.57 / 0.56 -> 0.77 / 0.67 (training / intra-class objects).
#   Measured with it, no gain: background swap on 0.9 of the images instead of 0.5 (0.80 / 0.67);
#   with that, reversed training pairs too (augment.reverse_pairs 0.5: 0.67 / 0.71), and those
#   with 128 px input (0.57 / 0.57 in 23 epochs); camera-frame targets (model.camera_frame:
#   0.67 / 0.60). Deployed with another object's bottleneck image as goal (make demo), the
#   reversal measured worse on intra-class objects (see align_demo.yaml, which leaves it off);
# - measured, no gain: train.precision bf16 with 100 epochs (77 fit the budget instead of 40;
#   validation loss 0.024 instead of 0.038): 0.70 / 0.67, and over 10 trials per object
#   0.79 / 0.69 against this config's 0.77 / 0.71; with a 128 px input through a 4x4 patch stem
#   (model.patch_stem, 27 epochs fit): 0.70 / 0.56; train.fine_rotation_weight 10 (10 trials):
#   0.69 / 0.62; the lateral-stretch networks re-exported with the reversal (10 trials):
#   0.72 / 0.63 and 0.81 / 0.54; camera_frame + train.free_symmetric_yaw (10 trials):
#   0.67 / 0.65;
# - on the current catalog (slice out of view, toaster and mug bottlenecks moved), retrained,
#   10 trials: 0.71 / 0.60; with augment.reverse_pairs 0.5, which restores the turn the
#   reversal halves near the bottleneck (README), 0.75 / 0.60: no gain, left off;
# - with the runtime's registration refinement after the network's stop (eval-align --refine,
#   AlignConfig::refine), two retrainings on the current catalog, 10 trials: 0.98 / 0.84 and
#   0.94 / 0.89, against 0.67 / 0.58 and 0.69 / 0.61 for the network alone on the same trials;
# - symmetric objects (catalog's rotational_symmetry, recorded per demonstration) are labelled
#   with the nearest equivalent bottleneck, always (not a setting: it is what the labels mean);
# - coarse + fine heads: the fine head (labels within 5 cm, normalised to that range) is used
#   when the coarse prediction is within 3 cm, where Algorithm 2 decides success (5 mm);
# - cosine LR over a wall-clock budget: the epochs end by time_budget_s whatever the load, so
#   40 epochs end first here: 620-680 s of epochs, 11.5 min for `train-align` in all on 2 cores.
name: align_compact
image_size: 128
model:
  backbone: compact-cnn
  input_size: 64
  compact_channels: [32, 64, 128, 128]
  hidden: [256]
  dropout: 0.1
  fine_radius_m: 0.05
  fine_switch_m: 0.03
  reverse_average: true
augment:
  enabled: true
  background_swap: 0.5
  camera_turn: 0.5
  recolour: 0.5
  max_shift_px: 0
data:
  goal_swap_fraction: 0.3
train:
  epochs: 40
  batch_size: 64
  lr: 0.001
  patience: 100
  time_budget_s: 840
