"""Self-supervised training of the contrastive_rgbd encoder on a buffer's own observations:
InfoNCE (symmetric, temperature tau) where the two views of a pair are two different
alignment observations of the same demonstration, and the other demonstrations of the batch
are the negatives. No labels, no downloads: what the robot collected autonomously."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from rarbot import constants as C
from rarbot.retrieval.encoders.contrastive import CnnConfig, RgbdCnn, save_checkpoint
from rarbot.retrieval.features import demo_images, entry_name


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 400
    demos_per_batch: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-4
    temperature: float = 0.1
    seed: int = 0
    split: str = "train"  # which demonstrations of the buffer to train on ("" = all)
    brightness: float = 0.15  # colour jitter amplitude (fraction of 255)


def _augment(rgb: torch.Tensor, depth: torch.Tensor, g: torch.Generator, cfg: TrainConfig):
    b = rgb.shape[0]
    x = rgb.float()
    gain = 1 + cfg.brightness * (2 * torch.rand(b, 1, 1, 3, generator=g) - 1)
    x = (x * gain).clamp(0, 255).to(torch.uint8)
    k = int(torch.randint(0, 4, (1,), generator=g))  # the gripper yaw is arbitrary
    return torch.rot90(x, k, dims=(1, 2)).contiguous(), torch.rot90(
        depth, k, dims=(1, 2)
    ).contiguous()


def _stack(data, demos: list[int], obs: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
    rgb = np.stack([data[d][0][i] for d, i in zip(demos, obs, strict=True)])
    depth = np.stack([data[d][1][i] for d, i in zip(demos, obs, strict=True)])
    return torch.from_numpy(rgb), torch.from_numpy(depth)


def train_contrastive(
    buffer,
    out_dir: str | Path,
    cfg: TrainConfig | None = None,
    net_cfg: CnnConfig | None = None,
    progress: bool = True,
) -> Path:
    """Trains and writes out_dir/encoder.pt; returns its path."""
    cfg = cfg or TrainConfig()
    net_cfg = net_cfg or CnnConfig()
    names = [entry_name(e) for e in buffer.entries if not cfg.split or str(e.split) == cfg.split]
    data = [demo_images(buffer, n)[:2] for n in names]
    data = [(r, d) for r, d in data if len(r) >= 2]
    if len(data) < 2:
        raise ValueError(
            f"need at least 2 demonstrations with >= 2 observations in split "
            f"{cfg.split!r} of the buffer, found {len(data)}"
        )
    g = torch.Generator().manual_seed(cfg.seed)
    torch.manual_seed(cfg.seed)
    net = RgbdCnn(net_cfg)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps)
    n = min(cfg.demos_per_batch, len(data))
    losses = []
    net.train()
    for _ in tqdm(range(cfg.steps), desc="train-encoder", disable=not progress):
        pick = torch.randperm(len(data), generator=g)[:n].tolist()
        first, second = [], []  # two different observations of each picked demonstration
        for p in pick:
            i, j = torch.randperm(len(data[p][0]), generator=g)[:2].tolist()
            first.append(i)
            second.append(j)
        a = _augment(*_stack(data, pick, first), g, cfg)
        b = _augment(*_stack(data, pick, second), g, cfg)
        za = F.normalize(net(*a), dim=1)
        zb = F.normalize(net(*b), dim=1)
        logits = za @ zb.T / cfg.temperature
        target = torch.arange(n)
        loss = (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target)) / 2
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(loss.item())
    net.eval()
    path = Path(out_dir) / C.ENCODER_CHECKPOINT_NAME
    save_checkpoint(
        net,
        net_cfg,
        path,
        {
            "train": asdict(cfg),
            "demos": len(data),
            "loss_first": losses[0],
            "loss_last": float(np.mean(losses[-20:])),
        },
    )
    return path
