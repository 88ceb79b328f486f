# rarbot experiment retrieval-backbones: the paper's Fig. 5. Queries: autonomous observations
# of the unseen objects of the training classes, collected with the current sampler, against
# the training memory. The paper's four (ResNet-50, CLIP, R3M, DINO) need their official
# weights (`rarbot weights fetch NAME`); without them they run random-initialised, and say so.
name: retrieval-backbones
train_objects: split:train
test_objects: split:intra
observations: 1000
query_observations: 100
seeds: [0]
encoders: [colour_shape, imagenet_effnet_lite0, imagenet_rn50, clip_vitb32, r3m_rn50, dino_vits16]
workers: 2
quick:
  observations: 300
  query_observations: 10
  encoders: [colour_shape, imagenet_effnet_lite0]
