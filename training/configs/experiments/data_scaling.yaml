# rarbot experiment data-scaling: the paper's Fig. 4. Every method with 1 and with 10
# demonstrations per training object (10 placements, each with its own autonomous
# observations), success over the 35 protocol objects.
name: data-scaling
train_objects: split:train
test_objects: protocol
methods: [rar, bc, vinn, bc-guapo]
demos_per_object: [1, 10]
observations: 1000
episodes: 10
seeds: [0]
vinn_k: [5]
max_policy_steps: 400
encoder: imagenet_effnet_lite0
align_config: training/configs/align_demo.yaml
bc_config: training/configs/bc_compact.yaml
guapo_config: training/configs/guapo_compact.yaml
workers: 2
quick:
  train_objects: [can_train_0, box_train_0, cup_train_0]
  test_objects: [can_train_0, box_train_0, cup_train_0, can_intra_0, box_intra_0, cup_intra_0]
  demos_per_object: [1, 3]  # the 1-demonstration memory and models are general-objects' quick ones
  observations: 300
  episodes: 2
  align_config: training/configs/align_demo_quick.yaml
  bc_config: training/configs/bc_quick.yaml
  guapo_config: training/configs/guapo_quick.yaml
