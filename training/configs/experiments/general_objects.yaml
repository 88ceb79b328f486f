# rarbot experiment general-objects: the paper's Fig. 6 (docs/results.md, "Experiments").
# Every method learns from one demonstration per training object and is tested 10 episodes on
# each of the paper's 35 protocol objects.
name: general-objects
train_objects: split:train
test_objects: protocol
methods: [rar, bc, vinn, bc-guapo]
demos_per_object: [1]
observations: 1000
episodes: 10
seeds: [0]
vinn_k: [1, 5, 10]          # the paper sweeps VINN's k
max_policy_steps: 400
encoder: imagenet_effnet_lite0
align_config: training/configs/align_demo.yaml
bc_config: training/configs/bc_compact.yaml
guapo_config: training/configs/guapo_compact.yaml
workers: 2
quick:                      # --quick: 3 training objects, their unseen same-class objects
  train_objects: [can_train_0, box_train_0, cup_train_0]
  test_objects: [can_train_0, box_train_0, cup_train_0, can_intra_0, box_intra_0, cup_intra_0]
  observations: 300
  episodes: 2
  vinn_k: [5]
  align_config: training/configs/align_demo_quick.yaml
  bc_config: training/configs/bc_quick.yaml
  guapo_config: training/configs/guapo_quick.yaml
