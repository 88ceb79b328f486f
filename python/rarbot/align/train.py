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
    all_splits = list(dict.fromkeys(cfg.data.train_splits + cfg.data.heldout_object_splits))
    if isinstance(buffer, (str, Path)):
        demos = D.load_buffer_demos(
            buffer, all_splits, cfg.image_size, cfg.data.max_obs_per_demo, progress
        )
    else:
        demos = list(buffer)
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
    # model.camera_frame: the heads learn the camera's displacement (labels here are d^E)
    camera = D.common_camera_xy(demos) if cfg.model.camera_frame else None

    def to_net(lab: np.ndarray) -> np.ndarray:
        return lab if camera is None else end_effector_to_camera(lab, camera)

    stats = D.LabelStats.fit(to_net(D.gather_labels(demos, idx[D.SPLIT_TRAIN])))
    net, info = build_network(cfg)
    if camera is not None:
        net.camera_xy.copy_(torch.tensor(camera, dtype=torch.float32))
    if info["weights_random"]:
        warnings.warn(
            f"training {cfg.name!r} on RANDOM frozen features ({cfg.model.backbone} without weights)",
            UserWarning,
            stacklevel=2,
        )
    net.label_mean.copy_(torch.tensor(stats.mean, dtype=torch.float32))
    net.label_std.copy_(torch.tensor(stats.std, dtype=torch.float32))
    frozen = cfg.model.backbone != "compact-cnn"
    fine = (not frozen) and cfg.model.fine_radius_m is not None
    if fine:  # the fine head's labels: zero mean, std half the radius (theta as sin, cos)
        r = cfg.model.fine_radius_m
        fine_stats = D.LabelStats(np.zeros(4), np.array([r / 2, r / 2, r / 2, 1.0]))
        net.fine_mean.copy_(torch.tensor(fine_stats.mean, dtype=torch.float32))
        net.fine_std.copy_(torch.tensor(fine_stats.std, dtype=torch.float32))
        w = cfg.train.fine_rotation_weight
        fine_columns = torch.tensor([1.0, 1.0, 1.0, w, w])
    y = {
        k: torch.tensor(
            stats.encode(to_net(D.gather_labels(demos, v))).reshape(-1, 5), dtype=torch.float32
        )
        for k, v in idx.splits.items()
    }

    img_demos = (
        demos  # the images the compact CNN trains on (pre-pooled when input_size is smaller)
    )
    if frozen:
        key = cache_key(
            cfg.model.backbone,
            info["weights_hash"],
            cfg.model.feature_pool,
            cfg.model.depth_size,
            cfg.image_size,
            cfg.model.table_quantile if cfg.model.mask_table else None,
        )
        cache_dir = out / "features_cache" if cfg.train.cache_features else None
        feats = demo_features(
            net.encoder, demos, cache_dir, key, cfg.train.feature_batch_size, progress
        )
        data = {k: _frozen_arrays(feats, v) if len(v) else None for k, v in idx.splits.items()}
        live, _ = data[D.SPLIT_TRAIN]
        mean, std = input_stats(live, net.encoder.dim - cfg.model.depth_size**2)
        net.head.set_input_stats(torch.cat([mean, mean]), torch.cat([std, std]))
        model = net.head
    else:
        train_depth = np.concatenate(
            [demos[i].obs_depth[j][None] for i, j in idx[D.SPLIT_TRAIN][:2000]]
        )
        net.depth_mean.fill_(float(train_depth.mean()))
        net.depth_std.fill_(float(max(train_depth.std(), 1e-3)))
        model = net
        if net.input_size < net.image_size:  # train on pre-pooled images (see pooled_demo)
            img_demos = [
                D.pooled_demo(d, net.input_size)
                for d in tqdm(demos, desc="pool images", disable=not progress, leave=False)
            ]

    def batch_inputs(split: str, sel: np.ndarray):
        """Network inputs of the pairs idx[split][sel] (frozen: cached features)."""
        if frozen:
            live_f, goal_f = data[split]
            return live_f[sel], goal_f[sel]
        rows = idx[split][sel]
        rl = torch.from_numpy(np.stack([img_demos[i].obs_rgb[j] for i, j in rows]))
        dl = torch.from_numpy(np.stack([img_demos[i].obs_depth[j] for i, j in rows]))
        rg = torch.from_numpy(np.stack([img_demos[i].goal_rgb for i, _ in rows]))
        dg = torch.from_numpy(np.stack([img_demos[i].goal_depth for i, _ in rows]))
        return rl, dl, rg, dg

    labels_train = D.gather_labels(demos, idx[D.SPLIT_TRAIN])
    table_goal_of = np.array(
        [np.nan if d.goal_table_depth is None else d.goal_table_depth for d in demos]
    )
    swap = None
    if not frozen and cfg.data.goal_swap_fraction > 0:
        swap = GoalSwapSampler.build(
            demos, idx[D.SPLIT_TRAIN], cfg.data.goal_swap_radius_m, cfg.data.goal_swap_neighbours
        )
    np_rng = np.random.default_rng(cfg.train.seed)

    def compact_train_batch(sel: np.ndarray):
        """Images, targets [B,5], physical labels [B,4] and table depths of one training batch,
        the last goal_swap_fraction of it replaced by small-displacement pairs."""
        rows = idx[D.SPLIT_TRAIN][sel]
        demo_i, live_j = rows[:, 0], rows[:, 1]
        goal_j = np.full(len(rows), -1)  # -1: the bottleneck observation o_b
        lab = labels_train[sel]
        n_swap = int(round(cfg.data.goal_swap_fraction * len(rows))) if swap else 0
        if n_swap:
            d, li, gi, rel = swap.sample(demo_i[-n_swap:], np_rng)
            keep = len(rows) - n_swap
            demo_i = np.concatenate([demo_i[:keep], d])
            live_j = np.concatenate([live_j[:keep], li])
            goal_j = np.concatenate([goal_j[:keep], gi])
            lab = np.concatenate([lab[:keep], rel])
        dm = [img_demos[i] for i in demo_i]
        rl = torch.from_numpy(np.stack([m.obs_rgb[j] for m, j in zip(dm, live_j, strict=True)]))
        dl = torch.from_numpy(np.stack([m.obs_depth[j] for m, j in zip(dm, live_j, strict=True)]))
        rg = torch.from_numpy(
            np.stack(
                [m.goal_rgb if j < 0 else m.obs_rgb[j] for m, j in zip(dm, goal_j, strict=True)]
            )
        )
        dg = torch.from_numpy(
            np.stack(
                [m.goal_depth if j < 0 else m.obs_depth[j] for m, j in zip(dm, goal_j, strict=True)]
            )
        )
        tg0 = table_goal_of[demo_i]
        live_z = np.array([m.labels[j, 2] for m, j in zip(dm, live_j, strict=True)])
        goal_z = np.array(
            [0.0 if j < 0 else m.labels[j, 2] for m, j in zip(dm, goal_j, strict=True)]
        )
        t_live = torch.tensor(tg0 - live_z, dtype=torch.float32)
        t_goal = torch.tensor(tg0 - goal_z, dtype=torch.float32)
        a = cfg.augment
        if a.enabled and (a.camera_turn > 0 or a.lateral_scale > 0):
            lab = lab.copy()
            rl, dl, rg, dg = camera_moves(
                demo_i, live_j, goal_j, lab, (rl, dl, rg, dg), t_live, t_goal
            )
        if a.enabled and a.reverse_pairs > 0:
            # after camera_moves, so that a turned view can be the goal too
            rl, dl, rg, dg, lab, t_live, t_goal = reverse_pairs(
                (rl, dl, rg, dg), lab, t_live, t_goal, a.reverse_pairs, gen
            )
        lab = to_net(lab)  # relabelled in the end-effector frame above, trained in the net's
        target = torch.tensor(stats.encode(lab), dtype=torch.float32)
        return (rl, dl, rg, dg), target, lab, t_live, t_goal, demo_i

    def camera_moves(demo_i, live_j, goal_j, lab, images, t_live, t_goal):
        """Camera turns (augment.camera_turn: the live image turned about the optical axis) and
        lateral stretches (augment.lateral_scale: live and goal magnified together) of random
        rows, relabelled in place in lab for the poses they imply. Both keep the camera looking
        down, so they commute; rows of demonstrations without wrist_camera_in_yaw_frame are
        left as they are."""
        a = cfg.augment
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

    def loss_weights(lab: np.ndarray) -> torch.Tensor | None:
        s = cfg.train.small_weight_scale_m
        if s <= 0:
            return None
        n = np.linalg.norm(lab[:, :3], axis=1)
        w = (s + np.median(np.linalg.norm(labels_train[:, :3], axis=1))) / (s + n)
        return torch.tensor(w, dtype=torch.float32)

    def forward(inputs):
        return net.head(*inputs) if frozen else net.forward_normalised(*inputs)

    @torch.no_grad()
    def predict(split: str, reverse: bool = False, low: bool = False) -> np.ndarray:
        """Raw outputs for the pairs of a split (reverse: each pair's goal as live, live as goal;
        low: autocast to bfloat16, the per-epoch validation under train.precision bf16)."""
        model.eval()
        n = len(idx[split])
        outs = []
        for s in range(0, n, 256):
            inputs = batch_inputs(split, np.arange(s, min(n, s + 256)))
            half = len(inputs) // 2
            with bf16_autocast(low):
                out = forward(inputs[half:] + inputs[:half] if reverse else inputs)
            outs.append(out.float())
        return torch.cat(outs).numpy() if outs else np.zeros((0, 10 if fine else 5), np.float32)

    def loss_and_physical(
        split: str, errors: bool = True, low: bool = False
    ) -> tuple[float | None, dict]:
        """One pass over a split: (normalised MSE, error summary in mm / degrees; {} when not
        `errors`, which saves the reversed pass of reverse_average). low: see predict."""
        if len(idx[split]) == 0:
            return None, {"n": 0}
        out = torch.from_numpy(predict(split, low=low))
        columns = yaw_columns(idx[split][:, 0])  # the training loss's free_symmetric_yaw mask
        sq = (out[:, :5] - y[split]).pow(2)
        loss = float((sq if columns is None else sq * columns).mean())
        if not errors:
            return loss, {}
        back = (
            torch.from_numpy(predict(split, reverse=True, low=low)) if net.reverse_average else None
        )
        with torch.no_grad():
            pred = net.displacement(out, back)  # coarse / fine, reversal, frame: as exported
        return loss, D.error_summary(pred.double().numpy(), D.gather_labels(demos, idx[split]))

    def physical(split: str) -> dict:
        return loss_and_physical(split)[1]

    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.train.lr, weight_decay=cfg.train.weight_decay)
    # cosine LR per batch over max(step / all steps, elapsed / time budget): with a time budget
    # the schedule completes within it whatever the machine's load, and training stops there
    steps_per_epoch = max(1, -(-len(idx[D.SPLIT_TRAIN]) // cfg.train.batch_size))
    total_steps, step, t_train = steps_per_epoch * max(cfg.train.epochs, 1), 0, time.time()
    budget = cfg.train.time_budget_s

    def progress_fraction() -> float:
        f = step / total_steps
        if budget:
            f = max(f, (time.time() - t_train) / budget)
        return min(f, 1.0)

    # train.free_symmetric_yaw: no (sin, cos) loss on the pairs of continuously symmetric objects
    continuous = torch.tensor([d.symmetry == 0 for d in demos])

    def yaw_columns(demo_i: np.ndarray) -> torch.Tensor | None:
        if not cfg.train.free_symmetric_yaw:
            return None
        free = continuous[torch.as_tensor(demo_i)]
        columns = torch.ones(len(demo_i), 5)
        columns[free, 3:] = 0.0
        return columns

    bf16 = cfg.train.precision == "bf16"
    if bf16 and not native_bf16():
        # Emulated bfloat16 measured 16x slower per step than fp32 (1,132 against 70 ms on an
        # AMD EPYC without AVX512-BF16, rarbot.bench.align_train_bench), so a run on a time
        # budget would fit a sixteenth of its epochs. bf16 is a speed setting (fp32 is what it
        # approximates): train in fp32 and say so; metrics record the precision that ran.
        warnings.warn(
            f"{cfg.name}: train.precision bf16, but this CPU has no native bfloat16 (emulated, "
            "about 16x slower per step than fp32): training in fp32",
            UserWarning,
            stacklevel=2,
        )
        bf16 = False
    gen = torch.Generator().manual_seed(cfg.train.seed)
    val_split = D.SPLIT_VAL_POSE if len(idx[D.SPLIT_VAL_POSE]) else D.SPLIT_TRAIN
    best, best_state, bad, history = float("inf"), None, 0, []
    n_train = len(idx[D.SPLIT_TRAIN])
    bar = tqdm(range(cfg.train.epochs), desc=f"train-align {cfg.name}", disable=not progress)
    for epoch in bar:
        if progress_fraction() >= 1.0:
            break
        model.train()
        if frozen:
            net.encoder.eval()
        perm = torch.randperm(n_train, generator=gen).numpy()
        total, seen = 0.0, 0
        for s in range(0, n_train, cfg.train.batch_size):
            sel = perm[s : s + cfg.train.batch_size]
            if len(sel) < 2 and n_train >= 2:
                continue  # BatchNorm needs two samples
            if frozen:
                inputs, target = batch_inputs(D.SPLIT_TRAIN, sel), y[D.SPLIT_TRAIN][sel]
                weights = loss_weights(labels_train[sel])
                demo_i = idx[D.SPLIT_TRAIN][sel][:, 0]
            else:
                inputs, target, lab, t_live, t_goal, demo_i = compact_train_batch(sel)
                weights = loss_weights(lab)
                if cfg.augment.enabled:
                    inputs = augment_batch(inputs, t_live, t_goal, cfg, gen)
            with bf16_autocast(bf16):
                raw = forward(inputs)
            raw = raw.float()
            columns = yaw_columns(demo_i)  # [B,5] or None
            sq = (raw[:, :5] - target).pow(2)
            err = (sq if columns is None else sq * columns).mean(1)
            loss = err.mean() if weights is None else (err * weights).mean()
            if fine:
                lab_b = labels_train[sel] if frozen else lab
                near = np.linalg.norm(lab_b[:, :3], axis=1) < cfg.model.fine_radius_m
                if near.any():
                    ft = torch.tensor(fine_stats.encode(lab_b[near]), dtype=torch.float32)
                    fe = (raw[torch.from_numpy(near), 5:] - ft).pow(2) * fine_columns
                    if columns is not None:
                        fe = fe * columns[torch.from_numpy(near)]
                    loss = loss + fe.mean(1).sum() / len(sel)
            for group in opt.param_groups:
                group["lr"] = cfg.train.lr * 0.5 * (1 + np.cos(np.pi * progress_fraction()))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            step += 1
            total += loss.item() * len(sel)
            seen += len(sel)
            if budget and progress_fraction() >= 1.0:
                break
        vl, ph = loss_and_physical(val_split, low=bf16)
        history.append(
            {
                "epoch": epoch + 1,
                "train_loss": total / max(seen, 1),
                "val_pose_loss": vl,
                "val_object_loss": loss_and_physical(D.SPLIT_VAL_OBJECT, False, bf16)[0],
                "lr": opt.param_groups[0]["lr"],
                "seconds": round(time.time() - t0, 1),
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
            best, best_state, bad = vl, copy.deepcopy(model.state_dict()), 0
        else:
            bad += 1
            if bad >= cfg.train.patience:
                break
    bar.close()
    if best_state is not None:
        model.load_state_dict(best_state)
    net.eval()
    metrics = {
        "name": cfg.name,
        "backbone": cfg.model.backbone,
        "weights_random": bool(info["weights_random"]),
        "weights_hash": info["weights_hash"],
        "config_hash": cfg.hash(),
        "epochs_run": len(history),
        "precision": "bf16" if bf16 else "fp32",  # what ran (train.precision is what was asked)
        "best_val_loss": best,
        "train_seconds": round(time.time() - t0, 2),
        "pairs": {k: v for k, v in idx.sizes().items() if k != TRAIN_SAMPLE},
        "label_stats": stats.to_dict(),
        "train": physical(TRAIN_SAMPLE),
        "val_pose": physical(D.SPLIT_VAL_POSE),
        "val_object": physical(D.SPLIT_VAL_OBJECT),
        "history": history,
    }
    save_checkpoint(out / CHECKPOINT_NAME, net, cfg, info, stats.to_dict(), metrics)
    (out / METRICS_NAME).write_text(json.dumps(metrics, indent=2) + "\n")
    _plot_curve(
        history,
        out / CURVE_NAME,
        f"{cfg.name} ({cfg.model.backbone}{', RANDOM weights' if info['weights_random'] else ''})",
    )
    manifest = None
    if export:
        from rarbot.align.export import export_network

        summary = {
            k: metrics[k]
            for k in (
                "train",
                "val_pose",
                "val_object",
                "epochs_run",
                "precision",
                "train_seconds",
                "weights_random",
            )
        }
        manifest = export_network(net, cfg, info, out, cfg.name, summary)
    return TrainResult(out, metrics, manifest)
