# The alignment network trained by `make demo` (10 objects x 1,000 observations): the compact
# RGB-D CNN with early fusion of live + goal, trained from scratch (the frozen ImageNet backbones
# need downloaded weights, except efficientnet-lite0, and their cached features cannot be
# background-augmented).
# - input pooled to 64 px inside the model (the exported contract still takes 128 px images);
# - background swap: the table is world-fixed during collection, so without it the network
#   servos on the table texture instead of the object (rotation error ~100 degrees in closed loop);
# - goal swap: pairs of nearby observations down to 0 mm (collected pairs start at ~12 mm);
# - no camera turns (see align_compact.yaml): in 12 epochs they cost more than they give
#   (make-demo protocol success 0.63 / 0.27 / 0.12 with them, 0.98 / 0.49 / 0.18 without);
# - recolour: half the pairs get one random colour map (channel permutation and gains) on the
#   object pixels of live and goal alike: each training class has one object, painted one way,
#   and without it the network learns the paint (protocol success 0.97 / 0.65 / 0.30 with it,
#   0.98-0.99 / 0.49-0.51 / 0.18-0.20 without; 1.00 / 0.57 / 0.28 with the lateral stretch too);
# - no reverse_average (align_compact.yaml has it): deployed, the goal image is the retrieved
#   training object's, and run reversed the unseen live object lands in the goal slot, where
#   training never put one. The same network without and with it, two protocol seeds:
#   0.99 / 0.69 / 0.32 -> 0.97 / 0.60 / 0.34 and 1.00 / 0.67 / 0.35 -> 0.99 / 0.61 / 0.34 (the
#   screw-bottle's unscrew 6-7/10 -> 1-2/10), though eval-align (own bottleneck image) gains;
# - symmetric objects (catalog's rotational_symmetry, recorded per demonstration) are labelled
#   with the nearest equivalent bottleneck, always (not a setting: it is what the labels mean);
# - coarse + fine heads: the fine head (labels within 5 cm, normalised to that range) is used
#   when the coarse prediction is within 3 cm, where Algorithm 2 decides success (5 mm);
# - cosine LR over a wall-clock budget: the epochs end by time_budget_s whatever the load, so
#   `train-align` fits 8 minutes on 2 cores (loading, pooling and export took 3.3 min more at load 10).
name: align_demo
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
  epochs: 12
  batch_size: 64
  lr: 0.001
  patience: 100
  time_budget_s: 270
