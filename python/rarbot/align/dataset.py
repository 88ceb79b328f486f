"""Training pairs for the alignment network: (o_i, o_b) from the same demonstration, label d^E_i.

Splits (deterministic given the seed):
- train: the observations of training demonstrations minus the held-out poses;
- val_pose: a fraction of each training demonstration's observations (unseen poses, seen objects);
- val_object: whole demonstrations of held-out objects (split "intra" in the buffer, or a fraction
  of the training objects).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rarbot import constants as C
from rarbot.align.errors import AlignDataError
from rarbot.align.frames import wrap_angle
from rarbot.align.symmetry import demo_symmetry, symmetric_labels

__all__ = ["AlignDataError", "wrap_angle"]  # re-exported (homes: errors.py, frames.py)

SPLIT_TRAIN = "train"
SPLIT_VAL_POSE = "val_pose"
SPLIT_VAL_OBJECT = "val_object"


@dataclass
class AlignDemo:
    name: str
    object_id: str
    object_class: str
    split: str
    goal_rgb: np.ndarray  # (H, W, 3) uint8, the bottleneck observation o_b
    goal_depth: np.ndarray  # (H, W) float32
    obs_rgb: np.ndarray  # (I, H, W, 3) uint8
    obs_depth: np.ndarray  # (I, H, W) float32
    labels: np.ndarray  # (I, 4) float64, d^E_i with theta wrapped to [-pi, pi)
    sha256: str = ""  # the demo file's sha256 (feature cache key); "" for in-memory demos
    # depth of the table in the goal image (the bottleneck height b_z above the table plane z=0,
    # camera looking straight down), or None when unknown: with it, the table depth in
    # observation i is goal_table_depth - label_z (background augmentation in training).
    goal_table_depth: float | None = None
    # the object's rotational symmetry (rarbot.align.symmetry: 1 none, n n-fold, 0 continuous)
    # and its axis (x, y) in the frame of b; targets are the labels towards the nearest
    # equivalent bottleneck (= labels without symmetry): what the network is trained on
    symmetry: int = 1
    axis_in_b: np.ndarray | None = None
    targets: np.ndarray | None = None
    # the wrist camera's (x, y) in the end-effector's yaw frame, when recorded (camera turns)
    camera_xy: np.ndarray | None = None
    task: str = ""  # the demonstration's task (cross-object goals pair demos of one task)

    def __post_init__(self):
        if self.targets is None:
            if self.symmetry != 1 and self.axis_in_b is None:
                raise AlignDataError(
                    f"demonstration {self.name!r}: rotational_symmetry {self.symmetry} needs the "
                    "object's axis (axis_in_b); expected [x, y] in the frame of b"
                )
            self.targets = symmetric_labels(self.labels, self.axis_in_b, self.symmetry)


TABLE_TOLERANCE_M = 0.003  # a pixel within this of the table depth (or deeper) is background


def table_depth_of(demo) -> float | None:
    """b_z when the goal image really shows the table at that depth (>= 2% of the pixels), else
    None (in-memory or synthetic demonstrations without a table plane)."""
    pose = getattr(demo, "bottleneck_pose", None)
    if pose is None or np.asarray(pose).shape != (4,):
        return None
    z = float(np.asarray(pose)[2])
    depth = np.asarray(demo.bottleneck_depth)
    if not np.isfinite(z) or np.mean(np.abs(depth - z) < TABLE_TOLERANCE_M) < 0.02:
        return None
    return z


def wrist_camera_xy(demo, where: str) -> np.ndarray | None:
    """The demonstration's attribute wrist_camera_in_yaw_frame as (x, y), or None if absent."""
    v = (getattr(demo, "attributes", None) or {}).get(C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME)
    if v is None:
        return None
    try:
        a = np.asarray(v, dtype=float) if isinstance(v, list) else None
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (3,) or not np.isfinite(a).all():
        raise AlignDataError(
            f"{where}: attribute '{C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME}': expected [x, y, z] in "
            f"metres, got {v!r}"
        )
    return a[:2]


def from_demonstration(
    name: str,
    demo,
    image_size: int,
    max_obs: int | None = None,
    sha256: str = "",
    source: str = "<memory>",
) -> AlignDemo:
    """Checks a rarbot.buffer.Demonstration for alignment use and keeps what training needs."""
    where = f"{source}: demonstration {name!r}"
    if (
        getattr(demo, "bottleneck_rgb", None) is None
        or getattr(demo, "bottleneck_depth", None) is None
        or np.asarray(demo.bottleneck_rgb).size == 0
    ):
        raise AlignDataError(
            f"{where}: field '{C.BOTTLENECK_RGB}': missing bottleneck observation o_b "
            "(the alignment goal); expected an (H, W, 3) uint8 image"
        )
    rgb_b = np.asarray(demo.bottleneck_rgb)
    depth_b = np.asarray(demo.bottleneck_depth)
    size = (image_size, image_size)
    if rgb_b.shape != (*size, 3) or rgb_b.dtype != np.uint8:
        raise AlignDataError(
            f"{where}: field '{C.BOTTLENECK_RGB}': expected uint8 {(*size, 3)}, got {rgb_b.dtype} {rgb_b.shape}"
        )
    if depth_b.shape != size or depth_b.dtype != np.float32:
        raise AlignDataError(
            f"{where}: field '{C.BOTTLENECK_DEPTH}': expected float32 {size}, got {depth_b.dtype} {depth_b.shape}"
        )
    obs_rgb, obs_depth, labels = (
        np.asarray(demo.obs_rgb),
        np.asarray(demo.obs_depth),
        np.asarray(demo.obs_label),
    )
    n = labels.shape[0] if labels.ndim == 2 else 0
    if n < 1:
        raise AlignDataError(
            f"{where}: field '{C.OBS_LABEL}': expected (I, 4) with I >= 1 observations, got {labels.shape}"
        )
    if obs_rgb.shape != (n, *size, 3) or obs_rgb.dtype != np.uint8:
        raise AlignDataError(
            f"{where}: field '{C.OBS_RGB}': expected uint8 {(n, *size, 3)}, got {obs_rgb.dtype} {obs_rgb.shape}"
        )
    if obs_depth.shape != (n, *size) or obs_depth.dtype != np.float32:
        raise AlignDataError(
            f"{where}: field '{C.OBS_DEPTH}': expected float32 {(n, *size)}, got {obs_depth.dtype} {obs_depth.shape}"
        )
    for fld, arr in (
        (C.OBS_DEPTH, obs_depth),
        (C.OBS_LABEL, labels),
        (C.BOTTLENECK_DEPTH, depth_b),
    ):
        if not np.isfinite(arr).all():
            raise AlignDataError(
                f"{where}: field '{fld}': contains NaN or Inf; expected finite values"
            )
    if max_obs is not None and n > max_obs:
        obs_rgb, obs_depth, labels = obs_rgb[:max_obs], obs_depth[:max_obs], labels[:max_obs]
    labels = labels.astype(np.float64).copy()
    labels[:, 3] = wrap_angle(labels[:, 3])
    order, axis = demo_symmetry(demo, where)
    return AlignDemo(
        name,
        demo.object_id,
        demo.object_class,
        demo.split,
        rgb_b,
        depth_b,
        obs_rgb,
        obs_depth,
        labels,
        sha256,
        table_depth_of(demo),
        order,
        axis,
        camera_xy=wrist_camera_xy(demo, where),
        task=str(getattr(demo, "task", "") or ""),
    )


def load_buffer_demos(
    buffer_path: str | Path,
    splits: list[str],
    image_size: int,
    max_obs: int | None = None,
    progress: bool = True,
    names: list[str] | None = None,
) -> list[AlignDemo]:
    """Every demonstration of the buffer whose split is in `splits` (and, when given, whose
    name is in `names`: e.g. the first N of each object, rarbot.baselines.bc.first_per_object)."""
    from tqdm import tqdm

    from rarbot.buffer import MemoryBuffer

    buf = MemoryBuffer.open(buffer_path)
    keep = None if names is None else set(names)
    entries = [e for e in buf.entries if e.split in splits and (keep is None or e.name in keep)]
    if not entries:
        raise AlignDataError(
            f"{buffer_path}: field 'split': no demonstrations with split in {splits} "
            f"(the buffer holds {len(buf)} demonstrations); expected at least one"
        )
    demos = []
    for e in tqdm(entries, desc="load demos", disable=not progress, leave=False):
        demos.append(
            from_demonstration(
                e.name,
                buf.load(e.name),
                image_size,
                max_obs,
                e.sha256,
                source=str(Path(buffer_path) / e.file),
            )
        )
    return demos


@dataclass
class PairIndex:
    """Pairs as (demo index, observation index) rows, per split."""

    splits: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.splits[name]

    def sizes(self) -> dict[str, int]:
        return {k: int(len(v)) for k, v in self.splits.items()}


def make_splits(
    demos: list[AlignDemo],
    train_splits: list[str],
    heldout_object_splits: list[str],
    heldout_object_fraction: float,
    heldout_pose_fraction: float,
    seed: int,
) -> PairIndex:
    if not demos:
        raise AlignDataError(
            "no demonstrations: the buffer is empty; expected at least one demonstration"
        )
    rng = np.random.default_rng(seed)
    train_demo = [i for i, d in enumerate(demos) if d.split in train_splits]
    object_demo = [
        i
        for i, d in enumerate(demos)
        if d.split in heldout_object_splits and d.split not in train_splits
    ]
    if not train_demo:
        raise AlignDataError(
            f"no demonstrations with split in {train_splits}; expected at least one to train on"
        )
    if not object_demo and heldout_object_fraction > 0:
        objects = sorted({demos[i].object_id for i in train_demo})
        k = int(round(heldout_object_fraction * len(objects)))
        if len(objects) >= 2 and k >= 1:
            held = set(rng.choice(objects, size=min(k, len(objects) - 1), replace=False).tolist())
            object_demo = [i for i in train_demo if demos[i].object_id in held]
            train_demo = [i for i in train_demo if demos[i].object_id not in held]
    train_rows, pose_rows, object_rows = [], [], []
    for i in train_demo:
        n = len(demos[i].labels)
        perm = rng.permutation(n)
        k = int(round(heldout_pose_fraction * n)) if n > 1 else 0
        pose_rows += [(i, j) for j in sorted(perm[:k].tolist())]
        train_rows += [(i, j) for j in sorted(perm[k:].tolist())]
    for i in object_demo:
        object_rows += [(i, j) for j in range(len(demos[i].labels))]

    def arr(rows):
        return np.asarray(rows, dtype=np.int64).reshape(-1, 2)

    return PairIndex(
        {
            SPLIT_TRAIN: arr(train_rows),
            SPLIT_VAL_POSE: arr(pose_rows),
            SPLIT_VAL_OBJECT: arr(object_rows),
        }
    )


def common_camera_xy(demos: list[AlignDemo]) -> np.ndarray:
    """The one wrist-camera offset (x, y) of all demonstrations (model.camera_frame needs it)."""
    if not demos:
        raise AlignDataError("no demonstrations: expected at least one")
    first = demos[0].camera_xy
    for d in demos:
        if d.camera_xy is None:
            raise AlignDataError(
                f"demonstration {d.name!r}: model.camera_frame needs the attribute "
                f"'{C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME}'; expected [x, y, z] in metres"
            )
        if not np.allclose(d.camera_xy, first, atol=1e-6):
            raise AlignDataError(
                f"demonstration {d.name!r}: attribute '{C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME}' "
                f"(x, y) = {list(d.camera_xy)}; expected the same offset as {demos[0].name!r}, "
                f"{list(first)} (model.camera_frame: one camera for all)"
            )
    return np.asarray(first, float)


def gather_labels(demos: list[AlignDemo], rows: np.ndarray) -> np.ndarray:
    """The training targets of the pairs (labels towards the nearest equivalent bottleneck)."""
    return np.stack([demos[i].targets[j] for i, j in rows]) if len(rows) else np.zeros((0, 4))


@dataclass
class LabelStats:
    mean: np.ndarray  # (4,)
    std: np.ndarray  # (4,)

    @staticmethod
    def fit(labels: np.ndarray) -> LabelStats:
        """Mean/std of x, y, z; theta is encoded as (sin, cos) and keeps mean 0, std 1."""
        if len(labels) == 0:
            raise AlignDataError("no training pairs: expected at least one labelled observation")
        mean, std = labels.mean(0), np.maximum(labels.std(0), 1e-6)
        mean[3], std[3] = 0.0, 1.0
        return LabelStats(mean, std)

    def encode(self, labels: np.ndarray) -> np.ndarray:
        """d^E [N,4] -> training targets [N,5]: normalised x, y, z, then sin, cos of theta."""
        xyz = (labels[:, :3] - self.mean[:3]) / self.std[:3]
        return np.column_stack([xyz, np.sin(labels[:, 3]), np.cos(labels[:, 3])])

    def decode(self, y: np.ndarray) -> np.ndarray:
        """Inverse of encode (numpy twin of rarbot.align.model.decode)."""
        xyz = y[:, :3] * self.std[:3] + self.mean[:3]
        return np.column_stack([xyz, np.arctan2(y[:, 3], y[:, 4])])

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}


def errors_physical(pred: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation error (mm) and rotation error (degrees) per pair."""
    t = np.linalg.norm(pred[:, :3] - true[:, :3], axis=1) * 1000.0
    r = np.abs(np.degrees(wrap_angle(pred[:, 3] - true[:, 3])))
    return t, r


def error_summary(pred: np.ndarray, true: np.ndarray) -> dict:
    if len(true) == 0:
        return {"n": 0}
    t, r = errors_physical(pred, true)
    return {
        "n": int(len(true)),
        "trans_mm_median": float(np.median(t)),
        "trans_mm_p95": float(np.percentile(t, 95)),
        "rot_deg_median": float(np.median(r)),
        "rot_deg_p95": float(np.percentile(r, 95)),
        "trans_mm_mean": float(t.mean()),
        "rot_deg_mean": float(r.mean()),
    }


def pooled_demo(demo: AlignDemo, size: int, chunk: int = 256) -> AlignDemo:
    """The demonstration with its images average-pooled to size x size (RGB as float32 in
    0..255): the compact CNN pools its input to model.input_size first and the preprocessing
    before that is per-pixel affine, so training on these is the exported network's computation
    at a quarter of the cost per batch (and of the augmentation)."""
    import dataclasses

    import torch
    import torch.nn.functional as F

    def pool_rgb(x: np.ndarray) -> np.ndarray:
        t = torch.from_numpy(np.ascontiguousarray(x)).permute(0, 3, 1, 2).float()
        return F.adaptive_avg_pool2d(t, size).permute(0, 2, 3, 1).contiguous().numpy()

    def pool_depth(x: np.ndarray) -> np.ndarray:
        return F.adaptive_avg_pool2d(torch.from_numpy(np.ascontiguousarray(x))[:, None], size)[
            :, 0
        ].numpy()

    def chunks(f, x):
        return np.concatenate([f(x[s : s + chunk]) for s in range(0, len(x), chunk)])

    return dataclasses.replace(
        demo,
        goal_rgb=pool_rgb(demo.goal_rgb[None])[0],
        goal_depth=pool_depth(demo.goal_depth[None])[0],
        obs_rgb=chunks(pool_rgb, demo.obs_rgb),
        obs_depth=chunks(pool_depth, demo.obs_depth),
    )
