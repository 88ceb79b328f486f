"""BC (paper Sec. IV-A): one closed-loop policy from the wrist RGB-D observation to the
end-effector twist and the gripper command, regressed on every demonstration frame of the
memory (trajectory/rgb, depth and the step's action). The network is the compact CNN trained
from scratch; preprocessing (uint8 -> [0, 1], depth standardised with the training frames'
statistics) and de-normalisation of the twist live inside the exported module, so the C++
runtime feeds raw observations: forward(rgb u8[B,H,W,3], depth f32[B,H,W]) ->
(twist f32[B,6], gripper f32[B,1]), manifest kind "policy" (docs/architecture.md)."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import yaml
from torch import nn
from tqdm import tqdm

from rarbot import constants as C
from rarbot.buffer import MemoryBuffer, ShapeError
from rarbot.weights.hashing import sha256_file

PARITY_TOL = 1e-5


@dataclass
class BCConfig:
    name: str = "bc_compact"
    image_size: int = 128
    input_size: int = 64  # the stacked RGB-D is average-pooled to this size inside the model
    channels: list[int] = field(default_factory=lambda: [32, 64, 96, 128])
    hidden: int = 256
    steps: int = 2000
    batch_size: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    gripper_weight: float = 1.0
    val_fraction: float = 0.1
    seed: int = 0

    @classmethod
    def from_yaml(cls, path: str | Path) -> BCConfig:
        data = yaml.safe_load(Path(path).read_text()) or {}
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(
                f"{path}: unknown BC config fields {unknown} (expected {sorted(names)})"
            )
        return cls(**data).validate(str(path))

    def validate(self, source: str = "<BCConfig>") -> BCConfig:
        checks = (
            ("image_size", self.image_size >= 8, ">= 8"),
            ("input_size", 1 <= self.input_size <= self.image_size, "in 1..image_size"),
            ("input_size", self.image_size % self.input_size == 0, "a divisor of image_size"),
            ("channels", len(self.channels) >= 1 and min(self.channels) >= 1, "positive widths"),
            ("hidden", self.hidden >= 1, ">= 1"),
            ("steps", self.steps >= 1, ">= 1"),
            ("batch_size", self.batch_size >= 1, ">= 1"),
            ("lr", self.lr > 0, "> 0"),
            ("val_fraction", 0 <= self.val_fraction < 1, "in [0, 1)"),
        )
        for name, ok, expected in checks:
            if not ok:
                raise ValueError(
                    f"{source}: {name}: expected {expected}, got {getattr(self, name)!r}"
                )
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def hash(self) -> str:
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()


class BCPolicyNet(nn.Module):
    """Compact CNN: RGB-D -> (twist [B, 6], gripper [B, 1]); raw observations in."""

    def __init__(self, cfg: BCConfig, stats: dict[str, np.ndarray]):
        super().__init__()
        self.pool = cfg.image_size // cfg.input_size
        layers: list[nn.Module] = []
        width = 4
        for i, c in enumerate(cfg.channels):
            k = 5 if i == 0 else 3
            layers += [
                nn.Conv2d(width, c, k, stride=2, padding=k // 2),
                nn.GroupNorm(min(8, c), c),
                nn.ReLU(inplace=True),
            ]
            width = c
        self.features = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(2), nn.Flatten())
        self.head = nn.Sequential(
            nn.Linear(width * 4, cfg.hidden), nn.ReLU(inplace=True), nn.Linear(cfg.hidden, 7)
        )
        self.register_buffer("depth_mean", torch.tensor(float(stats["depth_mean"])))
        self.register_buffer("depth_std", torch.tensor(float(stats["depth_std"])))
        self.register_buffer(
            "twist_mean", torch.as_tensor(stats["twist_mean"], dtype=torch.float32)
        )
        self.register_buffer("twist_std", torch.as_tensor(stats["twist_std"], dtype=torch.float32))

    def raw(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """The 7 outputs before de-normalisation (normalised twist, gripper logit)."""
        x = torch.cat(
            [
                rgb.permute(0, 3, 1, 2).float() / 255.0,
                ((depth - self.depth_mean) / self.depth_std).unsqueeze(1),
            ],
            1,
        )
        if self.pool > 1:
            x = nn.functional.avg_pool2d(x, self.pool)
        return self.head(self.features(x))

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        y = self.raw(rgb, depth)
        return y[:, :6] * self.twist_std + self.twist_mean, torch.sigmoid(y[:, 6:7])


@dataclass
class FrameData:
    rgb: np.ndarray  # (N, H, W, 3) uint8
    depth: np.ndarray  # (N, H, W) float32
    twist: np.ndarray  # (N, 6) float32
    gripper: np.ndarray  # (N,) float32
    demo: np.ndarray  # (N,) index into names
    step: np.ndarray  # (N,)
    names: list[str]
    dt: float


def load_frame_data(buffer: MemoryBuffer, split: str | None = "train") -> FrameData:
    """Every frame of every demonstration (of `split`; None: all) with its step's action.
    A demonstration without frames is refused naming its file and trajectory/rgb."""
    names = [e.name for e in buffer.entries if split is None or e.split == split]
    if not names:
        raise ValueError(f"{buffer.path}: no demonstrations of split {split!r} to train BC on")
    parts, dts = [], set()
    for k, name in enumerate(names):
        try:
            f = buffer.load_frames(name)
        except ShapeError as exc:
            raise ShapeError(
                exc.path,
                exc.field,
                "the wrist observation at every demonstration step (BC regresses actions on "
                "them: collect with frames, `rarbot collect` stores them)",
                exc.got,
            ) from exc
        parts.append((f, k))
        dts.add(round(f.dt, 9))
    if len(dts) != 1:
        raise ValueError(
            f"{buffer.path}: demonstrations of different dt {sorted(dts)} (BC learns one rate)"
        )
    cat = lambda key: np.concatenate([getattr(f, key) for f, _ in parts])  # noqa: E731
    steps = [np.arange(len(f.twist)) for f, _ in parts]
    return FrameData(
        rgb=cat("rgb"),
        depth=cat("depth"),
        twist=cat("twist").astype(np.float32),
        gripper=cat("gripper").astype(np.float32),
        demo=np.concatenate([np.full(len(f.twist), k) for f, k in parts]),
        step=np.concatenate(steps),
        names=names,
        dt=float(parts[0][0].dt),
    )


def frame_stats(data: FrameData) -> dict[str, np.ndarray]:
    std = data.twist.std(0)
    return {
        "depth_mean": np.float32(data.depth.mean()),
        "depth_std": np.float32(max(float(data.depth.std()), 1e-3)),
        "twist_mean": data.twist.mean(0),
        # a component the demonstrations never move (std 0) is left unscaled
        "twist_std": np.where(std > 1e-6, std, 1.0).astype(np.float32),
    }


def train_bc(
    buffer: MemoryBuffer, cfg: BCConfig, out_dir: str | Path, progress: bool = True
) -> tuple[BCPolicyNet, dict]:
    """Trains BC on the buffer's training frames; writes the learning curve (curve.csv) and the
    checkpoint (checkpoint.pt) into out_dir. Returns (network, info)."""
    cfg.validate()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = load_frame_data(buffer)
    h, w = data.rgb.shape[1:3]
    if (h, w) != (cfg.image_size, cfg.image_size):
        raise ValueError(
            f"{buffer.path}: frames of {h}x{w}; the config's image_size is {cfg.image_size} "
            f"(expected the buffer's size)"
        )
    rng = np.random.default_rng(cfg.seed)
    torch.manual_seed(cfg.seed)
    n = len(data.twist)
    val = rng.random(n) < cfg.val_fraction
    train_idx, val_idx = np.flatnonzero(~val), np.flatnonzero(val)
    stats = frame_stats(data)
    net = BCPolicyNet(cfg, stats)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps)
    tmean, tstd = torch.as_tensor(stats["twist_mean"]), torch.as_tensor(stats["twist_std"])

    def batch(idx: np.ndarray):
        return (
            torch.from_numpy(data.rgb[idx]),
            torch.from_numpy(data.depth[idx]),
            (torch.from_numpy(data.twist[idx]) - tmean) / tstd,
            torch.from_numpy(data.gripper[idx]),
        )

    def loss_of(idx: np.ndarray) -> tuple[torch.Tensor, float, float]:
        rgb, depth, twist, grip = batch(idx)
        y = net.raw(rgb, depth)
        mse = nn.functional.mse_loss(y[:, :6], twist)
        bce = nn.functional.binary_cross_entropy_with_logits(y[:, 6], grip)
        return mse + cfg.gripper_weight * bce, float(mse.detach()), float(bce.detach())

    curve_path = out / "curve.csv"
    with curve_path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["step", "train_loss", "train_twist_mse", "train_gripper_bce", "val_loss"])
        eval_every = max(1, cfg.steps // 20)
        for step in tqdm(range(1, cfg.steps + 1), desc="train-bc", disable=not progress):
            net.train()
            idx = rng.choice(train_idx, size=min(cfg.batch_size, len(train_idx)), replace=False)
            loss, mse, bce = loss_of(idx)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            if step % eval_every == 0 or step == cfg.steps:
                val_loss = ""
                if len(val_idx):
                    net.eval()
                    with torch.no_grad():
                        val_loss = f"{float(loss_of(val_idx[:512])[0]):.5f}"
                train = float(loss.detach())
                writer.writerow([step, f"{train:.5f}", f"{mse:.5f}", f"{bce:.5f}", val_loss])
    net.eval()
    info = {
        "frames": int(n),
        "train_frames": int(len(train_idx)),
        "val_frames": int(len(val_idx)),
        "demos": data.names,
        "dt": data.dt,
        "buffer": str(buffer.path),
    }
    torch.save(
        {"state": net.state_dict(), "config": cfg.to_dict(), "stats": stats, "info": info},
        out / "checkpoint.pt",
    )
    return net, info


def export_bc(net: BCPolicyNet, cfg: BCConfig, info: dict, out_dir: str | Path) -> Path:
    """Writes <out>/model.ts and <out>/manifest.json (kind "policy"), after checking the
    TorchScript module (saved and reloaded) against the eager one; returns the manifest path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    net.eval()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        ts = torch.jit.script(net)
    g = torch.Generator().manual_seed(0)
    s = cfg.image_size
    rgb = torch.randint(0, 256, (2, s, s, 3), dtype=torch.uint8, generator=g)
    depth = 0.2 + 0.6 * torch.rand((2, s, s), generator=g)
    artifact = out / C.MODEL_ARTIFACT_NAME
    tmp = artifact.with_suffix(".ts.tmp")
    ts.save(str(tmp))
    tmp.replace(artifact)
    with torch.no_grad():
        eager = net(rgb, depth)
        reloaded = torch.jit.load(str(artifact))(rgb, depth)
    err = max(float((a - b).abs().max()) for a, b in zip(eager, reloaded, strict=True))
    if not err <= PARITY_TOL:
        raise RuntimeError(
            f"{artifact}: TorchScript differs from eager by {err:.3g} > {PARITY_TOL}"
        )
    manifest = {
        "format": "rarbot.model",
        "kind": C.MODEL_KIND_POLICY,
        "name": out.name,
        "artifact": C.MODEL_ARTIFACT_NAME,
        "sha256": sha256_file(artifact),
        "config_hash": cfg.hash(),
        "image_size": [s, s],
        "inputs": [
            {"name": "rgb", "dtype": "uint8", "shape": ["B", s, s, 3]},
            {"name": "depth", "dtype": "float32", "shape": ["B", s, s]},
        ],
        "outputs": [
            {
                "name": "twist",
                "dtype": "float32",
                "shape": ["B", 6],
                "units": "m/s, rad/s",
                "frame": "end-effector",
            },
            {"name": "gripper", "dtype": "float32", "shape": ["B", 1]},
        ],
        "policy": {"method": "bc", "dt": info["dt"]},
        "backbone": "compact-cnn",
        "parity_max_abs_err": err,
        "training": info,
        "config": cfg.to_dict(),
    }
    path = out / C.MODEL_MANIFEST_NAME
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path
