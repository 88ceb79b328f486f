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
import torch.nn.functional as F
from tqdm import tqdm

from rarbot.align import dataset as D
from rarbot.align.checkpoint import CHECKPOINT_NAME, save_checkpoint
from rarbot.align.config import AlignConfig
from rarbot.align.features_cache import cache_key, demo_features
from rarbot.align.model import build_network

METRICS_NAME = "metrics.json"
CURVE_NAME = "learning_curve.png"


@dataclass
class TrainResult:
    out_dir: Path
    metrics: dict
    manifest: Path | None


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


def _augment(rgb: torch.Tensor, depth: torch.Tensor, cfg, gen: torch.Generator):
    """Colour jitter, depth noise and a small random shift (same for the whole batch item)."""
    a = cfg.augment
    x = rgb.float()
    b = rgb.shape[0]
    gain = 1 + a.color_jitter * (2 * torch.rand(b, 1, 1, 1, generator=gen) - 1)
    bias = 255 * a.color_jitter * (2 * torch.rand(b, 1, 1, 1, generator=gen) - 1)
    x = (x * gain + bias).clamp(0, 255)
    depth = depth + a.depth_noise_m * torch.randn(depth.shape, generator=gen)
    if a.max_shift_px > 0:
        dx, dy = (
            int(v) for v in torch.randint(-a.max_shift_px, a.max_shift_px + 1, (2,), generator=gen)
        )
        x = torch.roll(x, (dy, dx), dims=(1, 2))
        depth = torch.roll(depth, (dy, dx), dims=(1, 2))
    return x.round().to(torch.uint8), depth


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
    stats = D.LabelStats.fit(D.gather_labels(demos, idx[D.SPLIT_TRAIN]))
    net, info = build_network(cfg)
    if info["weights_random"]:
        warnings.warn(
            f"training {cfg.name!r} on RANDOM frozen features ({cfg.model.backbone} without weights)",
            UserWarning,
            stacklevel=2,
        )
    net.label_mean.copy_(torch.tensor(stats.mean, dtype=torch.float32))
    net.label_std.copy_(torch.tensor(stats.std, dtype=torch.float32))
    frozen = cfg.model.backbone != "compact-cnn"
    y = {
        k: torch.tensor(stats.encode(D.gather_labels(demos, v)).reshape(-1, 5), dtype=torch.float32)
        for k, v in idx.splits.items()
    }

    if frozen:
        key = cache_key(
            cfg.model.backbone,
            info["weights_hash"],
            cfg.model.feature_pool,
            cfg.model.depth_size,
            cfg.image_size,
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

    def batch_inputs(split: str, sel: np.ndarray):
        if frozen:
            live_f, goal_f = data[split]
            return live_f[sel], goal_f[sel]
        rows = idx[split][sel]
        rl = torch.from_numpy(np.stack([demos[i].obs_rgb[j] for i, j in rows]))
        dl = torch.from_numpy(np.stack([demos[i].obs_depth[j] for i, j in rows]))
        rg = torch.from_numpy(np.stack([demos[i].goal_rgb for i, _ in rows]))
        dg = torch.from_numpy(np.stack([demos[i].goal_depth for i, _ in rows]))
        return rl, dl, rg, dg

    def forward(inputs):
        return net.head(*inputs) if frozen else net.forward_normalised(*inputs)

    @torch.no_grad()
    def predict(split: str) -> np.ndarray:
        model.eval()
        n = len(idx[split])
        outs = [
            forward(batch_inputs(split, np.arange(s, min(n, s + 256)))) for s in range(0, n, 256)
        ]
        return torch.cat(outs).numpy() if outs else np.zeros((0, 5), np.float32)

    def loss_of(split: str) -> float | None:
        if len(idx[split]) == 0:
            return None
        return float(F.mse_loss(torch.from_numpy(predict(split)), y[split]))

    def physical(split: str) -> dict:
        pred = stats.decode(predict(split).astype(np.float64))
        return D.error_summary(pred, D.gather_labels(demos, idx[split]))

    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.train.lr, weight_decay=cfg.train.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(cfg.train.epochs, 1))
    gen = torch.Generator().manual_seed(cfg.train.seed)
    val_split = D.SPLIT_VAL_POSE if len(idx[D.SPLIT_VAL_POSE]) else D.SPLIT_TRAIN
    best, best_state, bad, history = float("inf"), None, 0, []
    n_train = len(idx[D.SPLIT_TRAIN])
    bar = tqdm(range(cfg.train.epochs), desc=f"train-align {cfg.name}", disable=not progress)
    for epoch in bar:
        model.train()
        if frozen:
            net.encoder.eval()
        perm = torch.randperm(n_train, generator=gen).numpy()
        total = 0.0
        for s in range(0, n_train, cfg.train.batch_size):
            sel = perm[s : s + cfg.train.batch_size]
            if len(sel) < 2 and n_train >= 2:
                continue  # BatchNorm needs two samples
            inputs = batch_inputs(D.SPLIT_TRAIN, sel)
            if not frozen and cfg.augment.enabled:
                rl, dl = _augment(inputs[0], inputs[1], cfg, gen)
                inputs = (rl, dl, inputs[2], inputs[3])
            loss = F.mse_loss(forward(inputs), y[D.SPLIT_TRAIN][sel])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += loss.item() * len(sel)
        sched.step()
        vl = loss_of(val_split)
        ph = physical(val_split)
        history.append(
            {
                "epoch": epoch + 1,
                "train_loss": total / n_train,
                "val_pose_loss": vl,
                "val_object_loss": loss_of(D.SPLIT_VAL_OBJECT),
                "val_pose_trans_mm": ph.get("trans_mm_median"),
                "val_pose_rot_deg": ph.get("rot_deg_median"),
            }
        )
        bar.set_postfix(
            train=f"{total / n_train:.4f}",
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
        "best_val_loss": best,
        "train_seconds": round(time.time() - t0, 2),
        "pairs": idx.sizes(),
        "label_stats": stats.to_dict(),
        "train": physical(D.SPLIT_TRAIN),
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
                "train_seconds",
                "weights_random",
            )
        }
        manifest = export_network(net, cfg, info, out, cfg.name, summary)
    return TrainResult(out, metrics, manifest)
