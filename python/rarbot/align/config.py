"""Typed configuration of the alignment network and its training (training/configs/align_*.yaml)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from rarbot import constants as C

BACKBONES = ("resnet50-frozen", "resnet18-frozen", "efficientnet-lite0-frozen", "compact-cnn")


# What was measured with each setting, kept or left off: docs/alignment.md.
@dataclass
class ModelConfig:
    backbone: str = "resnet50-frozen"  # one of BACKBONES
    # torchvision-format state dict for a frozen torchvision backbone; None -> rarbot's weights
    # registry (rarbot weights fetch imagenet_rn50) if present, else random features (warned).
    weights: str | None = None
    feature_pool: int = (
        2  # frozen backbones: adaptive average pool of the last map to PxP (keeps layout)
    )
    depth_size: int = 16  # depth downsampled to depth_size x depth_size
    # frozen backbones: paint the table (every pixel within table_tolerance of the depth
    # quantile table_quantile, or deeper) in the backbone's mean colour before encoding, inside
    # the exported model. Frozen features are cached, so background swap cannot hide the
    # world-fixed table from them; without this they servo on the table, not the object.
    mask_table: bool = False
    table_quantile: float = 0.8  # the table fills more than 1 - q of a wrist view
    hidden: list[int] = field(default_factory=lambda: [512, 256])
    dropout: float = 0.1
    compact_channels: list[int] = field(
        default_factory=lambda: [32, 64, 96, 128, 128]
    )  # compact-cnn
    # compact-cnn: the stacked input is average-pooled to input_size x input_size inside the
    # model (None: image_size); the exported contract still takes image_size images.
    input_size: int | None = None
    # compact-cnn: 0 = a 3x3 stride-2 first block; k > 0 = a learned k x k stride-k patch stem, so
    # a 128 px input reaches a 64 px input's grid from every pixel (measured: docs/alignment.md)
    patch_stem: int = 0
    # compact-cnn coarse + fine: a second head trained on the pairs with ||d_xyz|| < fine_radius_m
    # (normalised with their statistics), used in the exported module when the coarse prediction
    # is below fine_switch_m; None = one head
    fine_radius_m: float | None = None
    fine_switch_m: float = 0.03
    # the exported module returns the halfway transform between f(live, goal) and
    # f(goal, live)^-1 (model.average_with_reversed): cancels the bias for two views of one pose
    reverse_average: bool = False
    # heads trained on the wrist camera's displacement (frames.end_effector_to_camera), so an
    # uncertain turn is not an uncertain translation; needs wrist_camera_in_yaw_frame
    camera_frame: bool = False
    # false: f(o_live) -> d^E, the live observation only (BC-GUAPO's alignment, paper Sec. IV-A:
    # the affordance is recognised implicitly). The exported forward keeps the four inputs of
    # the contract and ignores the goal ones; the manifest records goal_conditioned false.
    goal_conditioned: bool = True


@dataclass
class AugmentConfig:
    enabled: bool = False  # off by default; only used by compact-cnn (frozen features are cached)
    color_jitter: float = 0.1  # +- brightness/contrast fraction
    depth_noise_m: float = 0.002  # std of additive depth noise, metres
    max_shift_px: int = 4  # random shift of live AND goal together (keeps the label valid)
    # probability that an image's background (table, floor) is another image's: the table is
    # world-fixed during collection, so without it the network servos on the table
    background_swap: float = 0.0
    # probability that a live image is turned about the optical axis and relabelled exactly:
    # close-ups at any yaw error; needs the demonstrations' wrist_camera_in_yaw_frame
    camera_turn: float = 0.0
    # probability that a pair shows the world stretched horizontally by a log-uniform factor in
    # [1/max, max], relabelled exactly (frames.stretch_laterally): wider or narrower objects
    lateral_scale: float = 0.0
    max_lateral_scale: float = 1.3
    # probability that a pair's object pixels get one random colour map in both images: unseen
    # objects are painted differently, and without it the network learns the paint
    recolour: float = 0.0
    # probability that a pair is given reversed (goal as live, inverse label), so the pairs
    # model.reverse_average feeds the network are of a kind it was trained on
    reverse_pairs: float = 0.0


@dataclass
class DataConfig:
    train_splits: list[str] = field(default_factory=lambda: ["train"])
    heldout_object_splits: list[str] = field(
        default_factory=lambda: ["intra"]
    )  # validation by object
    heldout_object_fraction: float = 0.0  # else: this fraction of training objects held out
    heldout_pose_fraction: float = 0.1  # fraction of each training demo's observations held out
    max_obs_per_demo: int | None = None
    # compact-cnn: this fraction of each batch takes as goal an observation within
    # goal_swap_radius_m of the bottleneck and as live one of its goal_swap_neighbours nearest
    # observations (itself included), labelled with their relative displacement: the collected
    # pairs never come closer than ~1 cm to b, and Algorithm 2 stops at 5 mm
    goal_swap_fraction: float = 0.0
    goal_swap_radius_m: float = 0.06
    goal_swap_neighbours: int = 24
    # compact-cnn: this fraction of each batch's bottleneck-goal pairs takes as goal the
    # bottleneck of ANOTHER training object of the same task, the label unchanged (the live
    # object's own bottleneck). At deployment on an unseen object the goal always shows another
    # object; without these pairs the network has only seen a goal of the live object itself.
    cross_object_goal_fraction: float = 0.0


@dataclass
class TrainConfig:
    epochs: int = 60
    batch_size: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-4
    patience: int = 10  # early stopping on validation (held-out poses) loss
    seed: int = 0
    num_threads: int = 2  # torch.set_num_threads (at most 2 on the shared machine)
    feature_batch_size: int = 64
    cache_features: bool = True  # frozen features on disk under <out>/features_cache
    # per-pair loss weight (s + median) / (s + ||d_xyz||) with s = small_weight_scale_m: precision
    # near the bottleneck decides success; 0 = plain MSE
    small_weight_scale_m: float = 0.0
    # wall-clock seconds for the epochs (None: no limit): the cosine LR runs on the larger of the
    # step and the time fraction, so a loaded machine gets fewer steps, not a cut-off schedule
    time_budget_s: float | None = None
    # "fp32" or "bf16" (the training forward pass autocast; weights, metrics, export stay fp32):
    # faster on native bfloat16; without it train_alignment warns and trains in fp32
    precision: str = "fp32"
    # no (sin, cos) loss for continuously symmetric objects, whose yaw label is a convention the
    # images do not show; needs model.camera_frame (the camera's target is then turn-free)
    free_symmetric_yaw: bool = False
    # weight of the fine head's (sin, cos) errors, which its units make ~33x cheaper than 5 mm
    fine_rotation_weight: float = 1.0


@dataclass
class AlignConfig:
    name: str = "align"
    image_size: int = C.IMAGE_SIZE
    model: ModelConfig = field(default_factory=ModelConfig)
    data: DataConfig = field(default_factory=DataConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)

    def validate(self) -> None:
        if self.model.backbone not in BACKBONES:
            raise ValueError(
                f"model.backbone: expected one of {BACKBONES}, got {self.model.backbone!r}"
            )
        if self.image_size < 32:
            raise ValueError(f"image_size: expected >= 32, got {self.image_size}")
        if self.model.input_size is not None and not 16 <= self.model.input_size <= self.image_size:
            raise ValueError(
                f"model.input_size: expected 16 <= input_size <= image_size ({self.image_size}), "
                f"got {self.model.input_size}"
            )
        if self.model.patch_stem:
            size = self.model.input_size or self.image_size
            if self.model.backbone != "compact-cnn":
                raise ValueError("model.patch_stem: only the compact-cnn has a stem")
            if self.model.patch_stem < 2 or size % self.model.patch_stem:
                raise ValueError(
                    "model.patch_stem: expected 0 or a k >= 2 that divides the input size "
                    f"({size}), got {self.model.patch_stem}"
                )
        if self.model.fine_radius_m is not None:
            if self.model.backbone != "compact-cnn":
                raise ValueError("model.fine_radius_m: only the compact-cnn has a fine head")
            if not 0 < self.model.fine_switch_m <= self.model.fine_radius_m:
                raise ValueError(
                    "model.fine_switch_m: expected 0 < fine_switch_m <= fine_radius_m "
                    f"({self.model.fine_radius_m}), got {self.model.fine_switch_m}"
                )
        if self.train.precision not in ("fp32", "bf16"):
            raise ValueError(
                f'train.precision: expected "fp32" or "bf16", got {self.train.precision!r}'
            )
        if self.train.free_symmetric_yaw and not self.model.camera_frame:
            raise ValueError(
                "train.free_symmetric_yaw: needs model.camera_frame: true (the end-effector's "
                "(x, y) target depends on the turn that is left free)"
            )
        if not isinstance(self.model.goal_conditioned, bool):
            raise ValueError(
                "model.goal_conditioned: expected true or false, got "
                f"{self.model.goal_conditioned!r}"
            )
        if not self.model.goal_conditioned:
            # what only makes sense with a goal input: pairs whose goal is not the bottleneck
            # (goal swap), pairs given reversed, and the forward/reversed average
            for key, value, off in (
                ("model.reverse_average", self.model.reverse_average, False),
                ("data.goal_swap_fraction", self.data.goal_swap_fraction, 0.0),
                ("data.cross_object_goal_fraction", self.data.cross_object_goal_fraction, 0.0),
                ("augment.reverse_pairs", self.augment.reverse_pairs, 0.0),
            ):
                if value != off:
                    raise ValueError(
                        f"{key}: expected {str(off).lower()} with model.goal_conditioned false "
                        f"(it swaps or reverses the goal, which the network does not see), "
                        f"got {value!r}"
                    )
        if self.train.num_threads < 1:
            raise ValueError("train.num_threads: expected >= 1")
        if not 0.0 <= self.data.goal_swap_fraction <= 1.0:
            raise ValueError("data.goal_swap_fraction: expected in [0, 1]")
        if not 0.0 <= self.data.cross_object_goal_fraction <= 1.0:
            raise ValueError("data.cross_object_goal_fraction: expected in [0, 1]")
        if not 0.0 <= self.augment.background_swap <= 1.0:
            raise ValueError("augment.background_swap: expected in [0, 1]")
        if not 0.0 < self.model.table_quantile <= 1.0:
            raise ValueError(
                f"model.table_quantile: expected in (0, 1], got {self.model.table_quantile}"
            )
        if not 0.0 <= self.augment.camera_turn <= 1.0:
            raise ValueError(
                f"augment.camera_turn: expected a probability in [0, 1], got {self.augment.camera_turn}"
            )
        for key in ("lateral_scale", "recolour", "reverse_pairs"):
            v = getattr(self.augment, key)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"augment.{key}: expected a probability in [0, 1], got {v}")
        if not 1.0 <= self.augment.max_lateral_scale <= 2.0:
            raise ValueError(
                "augment.max_lateral_scale: expected in [1, 2] (images magnified or shrunk at "
                f"most this much), got {self.augment.max_lateral_scale}"
            )
        if self.train.small_weight_scale_m < 0:
            raise ValueError("train.small_weight_scale_m: expected >= 0")
        if not 0.0 <= self.data.heldout_pose_fraction < 1.0:
            raise ValueError("data.heldout_pose_fraction: expected in [0, 1)")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def hash(self) -> str:
        """sha256 (hex, 16 digits) of the canonical JSON of the config."""
        text = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @staticmethod
    def from_dict(d: dict) -> AlignConfig:
        d = dict(d or {})
        sections = {
            "model": ModelConfig,
            "data": DataConfig,
            "train": TrainConfig,
            "augment": AugmentConfig,
        }
        kwargs = {}
        for key, value in d.items():
            if key in sections:
                cls = sections[key]
                names = {f.name for f in dataclasses.fields(cls)}
                unknown = set(value or {}) - names
                if unknown:
                    raise ValueError(
                        f"{key}: unknown keys {sorted(unknown)}; expected some of {sorted(names)}"
                    )
                kwargs[key] = cls(**(value or {}))
            elif key in ("name", "image_size"):
                kwargs[key] = value
            else:
                raise ValueError(f"unknown config key {key!r}")
        cfg = AlignConfig(**kwargs)
        cfg.validate()
        return cfg

    @staticmethod
    def load(path: str | Path) -> AlignConfig:
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except OSError as e:
            raise OSError(f"{path}: cannot read the alignment config: {e}") from e
        try:
            return AlignConfig.from_dict(data)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{path}: {e}") from e
