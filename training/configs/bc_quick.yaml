# BC (docs/baselines.md): a compact CNN from scratch, wrist RGB-D -> twist + gripper, regressed on
# every demonstration frame of the memory (rarbot train-bc).
name: bc_quick
image_size: 128
input_size: 64          # the RGB-D stack is average-pooled to 64 x 64 inside the model
channels: [32, 64, 96, 128]
hidden: 256
steps: 600               # --quick experiments: a first look (bc_compact: 2000)
batch_size: 64
lr: 0.001
weight_decay: 0.0001
gripper_weight: 1.0     # BCE on the gripper command beside the MSE on the normalised twist
val_fraction: 0.1       # frames held out (whole trajectory steps, every demo) for the curve
seed: 0
segment: auto           # approach + trajectory when the buffer has the approach frames
