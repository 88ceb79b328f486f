# rarbot experiment replay-vs-policy: the paper's Table I. Each task trained and tested in
# isolation; alignment + replay of the task's demonstration (no retrieval) vs BC-GUAPO with 1
# and 10 demonstrations, on an unseen object of the task's class.
name: replay-vs-policy
methods: [replay-oracle, bc-guapo]
tasks: [grasp_can, grasp_mug, unscrew_bottle, pour, close_bottle, insert_bread]
demos_per_object: [1, 10]
# true: each task's memory and models from its training object alone ("in isolation"); false:
# one memory and models over every task's training object, the task chosen by the oracle goal
# (docs/results.md: an aligner trained on one object missed the unseen object's height)
isolation: true
observations: 1000
episodes: 10
seeds: [0, 1, 2]
max_policy_steps: 400
encoder: imagenet_effnet_lite0
align_config: training/configs/align_demo.yaml
guapo_config: training/configs/guapo_compact.yaml
workers: 2
quick:
  tasks: [grasp_can, grasp_mug, pour]
  demos_per_object: [1, 3]
  observations: 200
  episodes: 3
  seeds: [0]
  align_config: training/configs/align_demo_quick.yaml
  guapo_config: training/configs/guapo_quick.yaml
