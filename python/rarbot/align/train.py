"""Training of the alignment network (paper Sec. III-C-2): MSE on normalised d^E (theta as sin, cos) over pairs
(o_i, o_b) of the same demonstration; validation on held-out poses and held-out objects in
physical units; early stopping; checkpoint + TorchScript export + learning curve."""

from __future__ import annotations

import copy
import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rarbot.align import dataset as D
from rarbot.align.augment import (
    augment_batch,
    random_scales,
    random_turns,
    reverse_pairs,
    turn_images,
    zoom_images,
)
from rarbot.align.checkpoint import CHECKPOINT_NAME, save_checkpoint
from rarbot.align.config import AlignConfig
from rarbot.align.features_cache import cache_key, demo_features
from rarbot.align.frames import (
    end_effector_to_camera,
    poses_from_labels,
    stretch_laterally,
    turn_about_camera,
)
from rarbot.align.goal_swap import GoalSwapSampler
from rarbot.align.model import build_network
from rarbot.align.symmetry import symmetric_relative_labels

METRICS_NAME = "metrics.json"
CURVE_NAME = "learning_curve.png"
TRAIN_SAMPLE = "train_sample"  # up to 2,000 training pairs for the final training-set metrics


@dataclass
class TrainResult:
    out_dir: Path
    metrics: dict
    manifest: Path | None


def bf16_autocast(enabled: bool):
    """train.precision bf16: the context the training steps' forward pass runs in (a no-op when
    not enabled); rarbot.bench.align_train_bench times the same."""
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=enabled)


def native_bf16() -> bool:
    """Whether this CPU runs bfloat16 natively (oneDNN); without it bf16 is emulated, slower."""
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


def _frozen_arrays(feats, rows):
    goal = np.stack([feats[i][0] for i, _ in rows])
    live = np.stack([feats[i][1][j] for i, j in rows])
    return torch.from_numpy(live), torch.from_numpy(goal)


def input_stats(live: torch.Tensor, n_rgb: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-dimension mean and ONE scale per group (backbone features, depth) from the live
    features of the training pairs, used for both the live and the goal half of the head's input.
    A group scale (not a per-dimension std) brings depth to the range of the features without
    blowing up dimensions that hardly vary in training: with one goal image per demonstration,
    per-dimension goal statistics would come from a handful of images and amplify any new
    object's goal features by orders of magnitude."""
    mean = live.mean(0)
    centred = live - mean
    std = torch.empty_like(mean)
    std[:n_rgb] = centred[:, :n_rgb].std().clamp_min(1e-6) if n_rgb else 1.0
    std[n_rgb:] = centred[:, n_rgb:].std().clamp_min(1e-6) if live.shape[1] > n_rgb else 1.0
    return mean, std


def _plot_curve(history: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    ep = [h["epoch"] for h in history]
    ax[0].plot(ep, [h["train_loss"] for h in history], label="train")
    ax[0].plot(ep, [h["val_pose_loss"] for h in history], label="val (held-out poses)")
    if any(h.get("val_object_loss") is not None for h in history):
        ax[0].plot(ep, [h.get("val_object_loss") for h in history], label="val (held-out objects)")
    (
        ax[0].set_yscale("log"),
        ax[0].set_xlabel("epoch"),
        ax[0].set_ylabel("MSE (normalised)"),
        ax[0].legend(),
    )
    ax[1].plot(ep, [h["val_pose_trans_mm"] for h in history], label="translation median (mm)")
    ax[1].plot(ep, [h["val_pose_rot_deg"] for h in history], label="rotation median (deg)")
    ax[1].set_xlabel("epoch"), ax[1].set_title("held-out poses"), ax[1].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def load_demos(
    buffer: str | Path | list[D.AlignDemo], cfg: AlignConfig, progress: bool
) -> list[D.AlignDemo]:
    """The demonstrations to train on: a buffer's (training and held-out object splits) or the
    given list."""
    if not isinstance(buffer, (str, Path)):
        return list(buffer)
    all_splits = list(dict.fromkeys(cfg.data.train_splits + cfg.data.heldout_object_splits))
    return D.load_buffer_demos(
        buffer, all_splits, cfg.image_size, cfg.data.max_obs_per_demo, progress
    )


def pair_index(demos: list[D.AlignDemo], cfg: AlignConfig) -> D.PairIndex:
    """The pairs of each split, plus TRAIN_SAMPLE (up to 2,000 training pairs, seeded)."""
    idx = D.make_splits(
        demos,
        cfg.data.train_splits,
        cfg.data.heldout_object_splits,
        cfg.data.heldout_object_fraction,
        cfg.data.heldout_pose_fraction,
        cfg.train.seed,
    )
    if len(idx[D.SPLIT_TRAIN]) == 0:
        raise D.AlignDataError("no training pairs after the split; expected at least one")
    sample_rng = np.random.default_rng(cfg.train.seed)
    n_tr = len(idx[D.SPLIT_TRAIN])
    idx.splits[TRAIN_SAMPLE] = idx[D.SPLIT_TRAIN][
        np.sort(sample_rng.choice(n_tr, size=min(n_tr, 2000), replace=False))
    ]
    return idx


def use_bf16(cfg: AlignConfig) -> bool:
    """Whether the training steps run in bfloat16: train.precision bf16 on a CPU that has it."""
    if cfg.train.precision != "bf16":
        return False
    if native_bf16():
        return True
    # Emulated bfloat16 measured 16x slower per step than fp32 (1,132 against 70 ms on an
    # AMD EPYC without AVX512-BF16, rarbot.bench.align_train_bench), so a run on a time
    # budget would fit a sixteenth of its epochs. bf16 is a speed setting (fp32 is what it
    # approximates): train in fp32 and say so; metrics record the precision that ran.
    warnings.warn(
        f"{cfg.name}: train.precision bf16, but this CPU has no native bfloat16 (emulated, "
        "about 16x slower per step than fp32): training in fp32",
        UserWarning,
        stacklevel=4,  # train_alignment's caller (via AlignmentRun.__init__)
    )
    return False


class AlignmentRun:
    """One training run's state (network, data, optimiser, schedule) and its steps, each method
    one job; train_alignment drives it. The seeding and the order of random draws are those of
    the single function it was split from (behaviour unchanged)."""

    def __init__(
        self,
        cfg: AlignConfig,
        demos: list[D.AlignDemo],
        idx: D.PairIndex,
        out: Path,
        progress: bool,
        t0: float,
    ):
        self.cfg, self.demos, self.idx, self.out = cfg, demos, idx, out
        self.progress, self.t0 = progress, t0
        # model.camera_frame: the heads learn the camera's displacement (labels here are d^E)
        self.camera = D.common_camera_xy(demos) if cfg.model.camera_frame else None
        self.stats = D.LabelStats.fit(self.to_net(D.gather_labels(demos, idx[D.SPLIT_TRAIN])))
        self.build_network()
        self.frozen = cfg.model.backbone != "compact-cnn"
        self.fine = (not self.frozen) and cfg.model.fine_radius_m is not None
        if self.fine:
            self.setup_fine_head()
        self.y = {
            k: torch.tensor(
                self.stats.encode(self.to_net(D.gather_labels(demos, v))).reshape(-1, 5),
                dtype=torch.float32,
            )
            for k, v in idx.splits.items()
        }
        # the images the compact CNN trains on (pre-pooled when input_size is smaller)
        self.img_demos = demos
        if self.frozen:
            self.prepare_frozen_inputs()
        else:
            self.prepare_compact_inputs()
        self.labels_train = D.gather_labels(demos, idx[D.SPLIT_TRAIN])
        self.table_goal_of = np.array(
            [np.nan if d.goal_table_depth is None else d.goal_table_depth for d in demos]
        )
        self.swap = None
        if not self.frozen and cfg.data.goal_swap_fraction > 0:
            self.swap = GoalSwapSampler.build(
                demos,
                idx[D.SPLIT_TRAIN],
                cfg.data.goal_swap_radius_m,
                cfg.data.goal_swap_neighbours,
            )
        self.cross_goals = self.same_task_others(demos, idx[D.SPLIT_TRAIN])
        self.np_rng = np.random.default_rng(cfg.train.seed)
        params = [p for p in self.model.parameters() if p.requires_grad]
        self.opt = torch.optim.AdamW(params, lr=cfg.train.lr, weight_decay=cfg.train.weight_decay)
        # cosine LR per batch over max(step / all steps, elapsed / time budget): with a time
        # budget the schedule completes within it whatever the machine's load, and training
        # stops there
        steps_per_epoch = max(1, -(-len(idx[D.SPLIT_TRAIN]) // cfg.train.batch_size))
        self.total_steps, self.step, self.t_train = (
            steps_per_epoch * max(cfg.train.epochs, 1),
            0,
            time.time(),
        )
        self.budget = cfg.train.time_budget_s
        # train.free_symmetric_yaw: no (sin, cos) loss on the pairs of continuously symmetric
        # objects
        self.continuous = torch.tensor([d.symmetry == 0 for d in demos])
        self.bf16 = use_bf16(cfg)
        self.gen = torch.Generator().manual_seed(cfg.train.seed)

    # ---- set-up ----
    def same_task_others(self, demos: list, train_rows: np.ndarray) -> list[np.ndarray] | None:
        """For data.cross_object_goal_fraction: per demo, the training demos of the same task
        and another object (their bottlenecks are its cross-object goals); None when off."""
        if self.frozen or self.cfg.data.cross_object_goal_fraction <= 0:
            return None
        trained = set(np.unique(train_rows[:, 0]).tolist())
        return [
            np.array(
                [
                    k
                    for k, o in enumerate(demos)
                    if k in trained and o.task == d.task and o.object_id != d.object_id
                ],
                dtype=np.int64,
            )
            for d in demos
        ]

    def cross_object_goal_demos(self, demo_i: np.ndarray, goal_j: np.ndarray) -> np.ndarray:
        """Whose bottleneck each row's goal shows: its own demo, or for a random
        cross_object_goal_fraction of the bottleneck-goal rows another object's of its task."""
        goal_demo = demo_i.copy()
        if self.cross_goals is None:
            return goal_demo
        has_other = np.array([len(self.cross_goals[i]) > 0 for i in demo_i]) & (goal_j < 0)
        cand = np.nonzero(has_other)[0]
        n = min(len(cand), int(round(self.cfg.data.cross_object_goal_fraction * len(demo_i))))
        for k in self.np_rng.choice(cand, size=n, replace=False) if n else []:
            others = self.cross_goals[demo_i[k]]
            goal_demo[k] = others[self.np_rng.integers(len(others))]
        return goal_demo

    def to_net(self, lab: np.ndarray) -> np.ndarray:
        """Labels d^E -> what the heads learn (the camera's displacement with camera_frame)."""
        return lab if self.camera is None else end_effector_to_camera(lab, self.camera)

    def build_network(self) -> None:
        """The network with the camera offset and the label statistics in its buffers."""
        cfg = self.cfg
        self.net, self.info = build_network(cfg)
        if self.camera is not None:
            self.net.camera_xy.copy_(torch.tensor(self.camera, dtype=torch.float32))
        if self.info["weights_random"]:
            warnings.warn(
                f"training {cfg.name!r} on RANDOM frozen features ({cfg.model.backbone} without "
                "weights)",
                UserWarning,
                stacklevel=4,
            )
        self.net.label_mean.copy_(torch.tensor(self.stats.mean, dtype=torch.float32))
        self.net.label_std.copy_(torch.tensor(self.stats.std, dtype=torch.float32))

    def setup_fine_head(self) -> None:
        """The fine head's labels: zero mean, std half the radius (theta as sin, cos)."""
        r = self.cfg.model.fine_radius_m
        self.fine_stats = D.LabelStats(np.zeros(4), np.array([r / 2, r / 2, r / 2, 1.0]))
        self.net.fine_mean.copy_(torch.tensor(self.fine_stats.mean, dtype=torch.float32))
        self.net.fine_std.copy_(torch.tensor(self.fine_stats.std, dtype=torch.float32))
        w = self.cfg.train.fine_rotation_weight
        self.fine_columns = torch.tensor([1.0, 1.0, 1.0, w, w])

    def prepare_frozen_inputs(self) -> None:
        """Frozen backbone: the features of every image, once (cached on disk), and the head's
        input statistics; only the head trains."""
        cfg, net = self.cfg, self.net
        key = cache_key(
            cfg.model.backbone,
            self.info["weights_hash"],
            cfg.model.feature_pool,
            cfg.model.depth_size,
            cfg.image_size,
            cfg.model.table_quantile if cfg.model.mask_table else None,
        )
        cache_dir = self.out / "features_cache" if cfg.train.cache_features else None
        feats = demo_features(
            net.encoder, self.demos, cache_dir, key, cfg.train.feature_batch_size, self.progress
        )
        self.data = {
            k: _frozen_arrays(feats, v) if len(v) else None for k, v in self.idx.splits.items()
        }
        live, _ = self.data[D.SPLIT_TRAIN]
        mean, std = input_stats(live, net.encoder.dim - cfg.model.depth_size**2)
        net.head.set_image_stats(mean, std)
        self.model = net.head

    def prepare_compact_inputs(self) -> None:
        """Compact CNN: the depth statistics and, with a smaller input_size, the pre-pooled
        images (see dataset.pooled_demo)."""
        net = self.net
        train_depth = np.concatenate(
            [self.demos[i].obs_depth[j][None] for i, j in self.idx[D.SPLIT_TRAIN][:2000]]
        )
        net.depth_mean.fill_(float(train_depth.mean()))
        net.depth_std.fill_(float(max(train_depth.std(), 1e-3)))
        self.model = net
        if net.input_size < net.image_size:
            self.img_demos = [
                D.pooled_demo(d, net.input_size)
                for d in tqdm(
                    self.demos, desc="pool images", disable=not self.progress, leave=False
                )
            ]

    # ---- batches ----
    def batch_inputs(self, split: str, sel: np.ndarray):
        """Network inputs of the pairs idx[split][sel] (frozen: cached features)."""
        if self.frozen:
            live_f, goal_f = self.data[split]
            return live_f[sel], goal_f[sel]
        rows = self.idx[split][sel]
        img = self.img_demos
        rl = torch.from_numpy(np.stack([img[i].obs_rgb[j] for i, j in rows]))
        dl = torch.from_numpy(np.stack([img[i].obs_depth[j] for i, j in rows]))
        rg = torch.from_numpy(np.stack([img[i].goal_rgb for i, _ in rows]))
        dg = torch.from_numpy(np.stack([img[i].goal_depth for i, _ in rows]))
        return rl, dl, rg, dg

    def compact_train_batch(self, sel: np.ndarray):
        """Images, targets [B,5], physical labels [B,4] and table depths of one training batch,
        the last goal_swap_fraction of it replaced by small-displacement pairs."""
        cfg = self.cfg
        rows = self.idx[D.SPLIT_TRAIN][sel]
        demo_i, live_j = rows[:, 0], rows[:, 1]
        goal_j = np.full(len(rows), -1)  # -1: the bottleneck observation o_b
        lab = self.labels_train[sel]
        n_swap = int(round(cfg.data.goal_swap_fraction * len(rows))) if self.swap else 0
        if n_swap:
            d, li, gi, rel = self.swap.sample(demo_i[-n_swap:], self.np_rng)
            keep = len(rows) - n_swap
            demo_i = np.concatenate([demo_i[:keep], d])
            live_j = np.concatenate([live_j[:keep], li])
            goal_j = np.concatenate([goal_j[:keep], gi])
            lab = np.concatenate([lab[:keep], rel])
        dm = [self.img_demos[i] for i in demo_i]
        goal_demo = self.cross_object_goal_demos(demo_i, goal_j)
        pairs = list(zip(dm, live_j, strict=True))
        goals = list(zip([self.img_demos[i] for i in goal_demo], goal_j, strict=True))
        rl = torch.from_numpy(np.stack([m.obs_rgb[j] for m, j in pairs]))
        dl = torch.from_numpy(np.stack([m.obs_depth[j] for m, j in pairs]))
        rg = torch.from_numpy(np.stack([m.goal_rgb if j < 0 else m.obs_rgb[j] for m, j in goals]))
        dg = torch.from_numpy(
            np.stack([m.goal_depth if j < 0 else m.obs_depth[j] for m, j in goals])
        )
        tg0 = self.table_goal_of[demo_i]
        live_z = np.array([m.labels[j, 2] for m, j in pairs])
        goal_z = np.array([0.0 if j < 0 else m.labels[j, 2] for m, j in goals])
        t_live = torch.tensor(tg0 - live_z, dtype=torch.float32)
        # a cross-object goal shows the table at its own demo's bottleneck height
        t_goal = torch.tensor(self.table_goal_of[goal_demo] - goal_z, dtype=torch.float32)
        a = cfg.augment
        if a.enabled and (a.camera_turn > 0 or a.lateral_scale > 0):
            lab = lab.copy()
            rl, dl, rg, dg = self.camera_moves(
                demo_i, live_j, goal_j, lab, (rl, dl, rg, dg), t_live, t_goal
            )
        if a.enabled and a.reverse_pairs > 0:
            # after camera_moves, so that a turned view can be the goal too
            rl, dl, rg, dg, lab, t_live, t_goal = reverse_pairs(
                (rl, dl, rg, dg), lab, t_live, t_goal, a.reverse_pairs, self.gen
            )
        lab = self.to_net(lab)  # relabelled in the end-effector frame above, trained in the net's
        target = torch.tensor(self.stats.encode(lab), dtype=torch.float32)
        return (rl, dl, rg, dg), target, lab, t_live, t_goal, demo_i

    def camera_moves(self, demo_i, live_j, goal_j, lab, images, t_live, t_goal):
        """Camera turns (augment.camera_turn: the live image turned about the optical axis) and
        lateral stretches (augment.lateral_scale: live and goal magnified together) of random
        rows, relabelled in place in lab for the poses they imply. Both keep the camera looking
        down, so they commute; rows of demonstrations without wrist_camera_in_yaw_frame are
        left as they are."""
        a, gen, demos = self.cfg.augment, self.gen, self.demos
        n = len(demo_i)
        alpha = random_turns(n, a.camera_turn, gen).numpy().astype(np.float64)
        scale = random_scales(n, a.lateral_scale, a.max_lateral_scale, gen).numpy()
        scale = scale.astype(np.float64)
        moved = (alpha != 0) | (scale != 1)
        rows = [k for k in np.nonzero(moved)[0] if demos[demo_i[k]].camera_xy is not None]
        if not rows:
            return images
        for k in rows:
            d = demos[demo_i[k]]
            p = turn_about_camera(
                poses_from_labels(d.labels[live_j[k]][None]), alpha[k : k + 1], d.camera_xy
            )
            q = np.zeros((1, 4)) if goal_j[k] < 0 else poses_from_labels(d.labels[goal_j[k]][None])
            p, q = (stretch_laterally(x, scale[k : k + 1], d.camera_xy) for x in (p, q))
            axis = None if d.axis_in_b is None else scale[k] * np.asarray(d.axis_in_b)
            lab[k] = symmetric_relative_labels(p, q, axis, d.symmetry)[0]
        rl, dl, rg, dg = images
        rl, dl = rl.clone(), dl.clone()
        turned = [k for k in rows if alpha[k] != 0]
        if turned:
            i = torch.as_tensor(turned)
            rl[i], dl[i] = turn_images(rl[i], dl[i], torch.from_numpy(alpha[turned]), t_live[i])
        # only the stretched rows are resampled (a zoom by 1 is the identity, at a cost)
        stretched = [k for k in rows if scale[k] != 1]
        if stretched:
            i = torch.as_tensor(stretched)
            k_t = torch.from_numpy(scale[stretched]).float()
            rg, dg = rg.clone(), dg.clone()
            rl[i], dl[i] = zoom_images(rl[i], dl[i], k_t, t_live[i])
            rg[i], dg[i] = zoom_images(rg[i], dg[i], k_t, t_goal[i])
        return rl, dl, rg, dg

    # ---- losses ----
    def loss_weights(self, lab: np.ndarray) -> torch.Tensor | None:
        """train.small_weight_scale_m: per-pair weights (s + median) / (s + ||d_xyz||)."""
        s = self.cfg.train.small_weight_scale_m
        if s <= 0:
            return None
        n = np.linalg.norm(lab[:, :3], axis=1)
        w = (s + np.median(np.linalg.norm(self.labels_train[:, :3], axis=1))) / (s + n)
        return torch.tensor(w, dtype=torch.float32)

    def yaw_columns(self, demo_i: np.ndarray) -> torch.Tensor | None:
        """train.free_symmetric_yaw: a [B,5] mask without the (sin, cos) of continuously
        symmetric objects; None without the option."""
        if not self.cfg.train.free_symmetric_yaw:
            return None
        free = self.continuous[torch.as_tensor(demo_i)]
        columns = torch.ones(len(demo_i), 5)
        columns[free, 3:] = 0.0
        return columns

    def forward(self, inputs):
        return self.net.head(*inputs) if self.frozen else self.net.forward_normalised(*inputs)

    def batch_loss(self, sel: np.ndarray) -> torch.Tensor:
        """The training loss of the training pairs `sel` (augmented, weighted, fine head)."""
        cfg = self.cfg
        if self.frozen:
            inputs, target = self.batch_inputs(D.SPLIT_TRAIN, sel), self.y[D.SPLIT_TRAIN][sel]
            weights = self.loss_weights(self.labels_train[sel])
            demo_i = self.idx[D.SPLIT_TRAIN][sel][:, 0]
        else:
            inputs, target, lab, t_live, t_goal, demo_i = self.compact_train_batch(sel)
            weights = self.loss_weights(lab)
            if cfg.augment.enabled:
                inputs = augment_batch(inputs, t_live, t_goal, cfg, self.gen)
        with bf16_autocast(self.bf16):
            raw = self.forward(inputs)
        raw = raw.float()
        columns = self.yaw_columns(demo_i)  # [B,5] or None
        sq = (raw[:, :5] - target).pow(2)
        err = (sq if columns is None else sq * columns).mean(1)
        loss = err.mean() if weights is None else (err * weights).mean()
        if self.fine:
            lab_b = self.labels_train[sel] if self.frozen else lab
            near = np.linalg.norm(lab_b[:, :3], axis=1) < cfg.model.fine_radius_m
            if near.any():
                ft = torch.tensor(self.fine_stats.encode(lab_b[near]), dtype=torch.float32)
                fe = (raw[torch.from_numpy(near), 5:] - ft).pow(2) * self.fine_columns
                if columns is not None:
                    fe = fe * columns[torch.from_numpy(near)]
                loss = loss + fe.mean(1).sum() / len(sel)
        return loss

    # ---- evaluation ----
    @torch.no_grad()
    def predict(self, split: str, reverse: bool = False, low: bool = False) -> np.ndarray:
        """Raw outputs for the pairs of a split (reverse: each pair's goal as live, live as goal;
        low: autocast to bfloat16, the per-epoch validation under train.precision bf16)."""
        self.model.eval()
        n = len(self.idx[split])
        outs = []
        for s in range(0, n, 256):
            inputs = self.batch_inputs(split, np.arange(s, min(n, s + 256)))
            half = len(inputs) // 2
            with bf16_autocast(low):
                out = self.forward(inputs[half:] + inputs[:half] if reverse else inputs)
            outs.append(out.float())
        if not outs:
            return np.zeros((0, 10 if self.fine else 5), np.float32)
        return torch.cat(outs).numpy()

    def loss_and_physical(
        self, split: str, errors: bool = True, low: bool = False
    ) -> tuple[float | None, dict]:
        """One pass over a split: (normalised MSE, error summary in mm / degrees; {} when not
        `errors`, which saves the reversed pass of reverse_average). low: see predict."""
        idx = self.idx
        if len(idx[split]) == 0:
            return None, {"n": 0}
        out = torch.from_numpy(self.predict(split, low=low))
        columns = self.yaw_columns(idx[split][:, 0])  # the training loss's free_symmetric_yaw mask
        sq = (out[:, :5] - self.y[split]).pow(2)
        loss = float((sq if columns is None else sq * columns).mean())
        if not errors:
            return loss, {}
        back = (
            torch.from_numpy(self.predict(split, reverse=True, low=low))
            if self.net.reverse_average
            else None
        )
        with torch.no_grad():
            pred = self.net.displacement(out, back)  # coarse / fine, reversal, frame: as exported
        return loss, D.error_summary(pred.double().numpy(), D.gather_labels(self.demos, idx[split]))

    def physical(self, split: str) -> dict:
        return self.loss_and_physical(split)[1]

    # ---- the loop ----
    def progress_fraction(self) -> float:
        f = self.step / self.total_steps
        if self.budget:
            f = max(f, (time.time() - self.t_train) / self.budget)
        return min(f, 1.0)

    def train_epoch(self) -> tuple[float, int]:
        """One pass over the training pairs in a random order: (summed loss, pairs seen)."""
        cfg = self.cfg
        self.model.train()
        if self.frozen:
            self.net.encoder.eval()
        n_train = len(self.idx[D.SPLIT_TRAIN])
        perm = torch.randperm(n_train, generator=self.gen).numpy()
        total, seen = 0.0, 0
        for s in range(0, n_train, cfg.train.batch_size):
            sel = perm[s : s + cfg.train.batch_size]
            if len(sel) < 2 and n_train >= 2:
                continue  # BatchNorm needs two samples
            loss = self.batch_loss(sel)
            for group in self.opt.param_groups:
                group["lr"] = cfg.train.lr * 0.5 * (1 + np.cos(np.pi * self.progress_fraction()))
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            self.step += 1
            total += loss.item() * len(sel)
            seen += len(sel)
            if self.budget and self.progress_fraction() >= 1.0:
                break
        return total, seen

    def fit(self) -> tuple[list[dict], float]:
        """Epochs until train.epochs, the time budget or early stopping on the validation loss;
        leaves the best epoch's weights in the network. Returns (history, best loss)."""
        cfg = self.cfg
        val_split = D.SPLIT_VAL_POSE if len(self.idx[D.SPLIT_VAL_POSE]) else D.SPLIT_TRAIN
        best, best_state, bad, history = float("inf"), None, 0, []
        bar = tqdm(
            range(cfg.train.epochs), desc=f"train-align {cfg.name}", disable=not self.progress
        )
        for epoch in bar:
            if self.progress_fraction() >= 1.0:
                break
            total, seen = self.train_epoch()
            vl, ph = self.loss_and_physical(val_split, low=self.bf16)
            history.append(
                {
                    "epoch": epoch + 1,
                    "train_loss": total / max(seen, 1),
                    "val_pose_loss": vl,
                    "val_object_loss": self.loss_and_physical(D.SPLIT_VAL_OBJECT, False, self.bf16)[
                        0
                    ],
                    "lr": self.opt.param_groups[0]["lr"],
                    "seconds": round(time.time() - self.t0, 1),
                    "val_pose_trans_mm": ph.get("trans_mm_median"),
                    "val_pose_rot_deg": ph.get("rot_deg_median"),
                }
            )
            bar.set_postfix(
                train=f"{total / max(seen, 1):.4f}",
                val=f"{vl:.4f}",
                mm=f"{ph.get('trans_mm_median', 0):.1f}",
            )
            if vl < best - 1e-6:
                best, best_state, bad = vl, copy.deepcopy(self.model.state_dict()), 0
            else:
                bad += 1
                if bad >= cfg.train.patience:
                    break
        bar.close()
        if best_state is not None:
            self.model.load_state_dict(best_state)
        self.net.eval()
        return history, best

    def metrics(self, history: list[dict], best: float) -> dict:
        cfg, info = self.cfg, self.info
        return {
            "name": cfg.name,
            "backbone": cfg.model.backbone,
            "goal_conditioned": bool(cfg.model.goal_conditioned),
            "weights_random": bool(info["weights_random"]),
            "weights_hash": info["weights_hash"],
            "config_hash": cfg.hash(),
            "epochs_run": len(history),
            "precision": "bf16" if self.bf16 else "fp32",  # what ran (train.precision: asked)
            "best_val_loss": best,
            "train_seconds": round(time.time() - self.t0, 2),
            "pairs": {k: v for k, v in self.idx.sizes().items() if k != TRAIN_SAMPLE},
            "label_stats": self.stats.to_dict(),
            "train": self.physical(TRAIN_SAMPLE),
            "val_pose": self.physical(D.SPLIT_VAL_POSE),
            "val_object": self.physical(D.SPLIT_VAL_OBJECT),
            "history": history,
        }


def write_outputs(run: AlignmentRun, metrics: dict) -> None:
    """The checkpoint, metrics.json and the learning curve in the run's directory."""
    cfg, info, out = run.cfg, run.info, run.out
    save_checkpoint(out / CHECKPOINT_NAME, run.net, cfg, info, run.stats.to_dict(), metrics)
    (out / METRICS_NAME).write_text(json.dumps(metrics, indent=2) + "\n")
    _plot_curve(
        metrics["history"],
        out / CURVE_NAME,
        f"{cfg.name} ({cfg.model.backbone}{', RANDOM weights' if info['weights_random'] else ''})",
    )


def export_run(run: AlignmentRun, metrics: dict) -> Path:
    """TorchScript + manifest of the trained network, with the metrics' summary."""
    from rarbot.align.export import export_network

    keys = (
        "train",
        "val_pose",
        "val_object",
        "epochs_run",
        "precision",
        "train_seconds",
        "weights_random",
    )
    summary = {k: metrics[k] for k in keys}
    return export_network(run.net, run.cfg, run.info, run.out, run.cfg.name, summary)


def train_alignment(
    buffer: str | Path | list[D.AlignDemo],
    cfg: AlignConfig,
    out_dir: str | Path,
    progress: bool = True,
    export: bool = True,
) -> TrainResult:
    cfg.validate()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(min(cfg.train.num_threads, 2))
    torch.manual_seed(cfg.train.seed)
    t0 = time.time()
    demos = load_demos(buffer, cfg, progress)
    run = AlignmentRun(cfg, demos, pair_index(demos, cfg), out, progress, t0)
    metrics = run.metrics(*run.fit())
    write_outputs(run, metrics)
    manifest = export_run(run, metrics) if export else None
    return TrainResult(out, metrics, manifest)
