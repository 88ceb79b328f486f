"""BC (paper Sec. IV-A): one closed-loop policy from the wrist RGB-D observation to the
end-effector twist and the gripper command, regressed on every demonstration frame of the
memory (the frames and the step's action). Two networks, one contract:

- "compact-cnn": the compact CNN trained from scratch (BCPolicyNet);
- a frozen pretrained backbone (the aligner's, rarbot.align.backbones: "resnet18-frozen",
  "resnet50-frozen", "efficientnet-lite0-frozen"; FrozenBCPolicyNet), the paper's setting: the
  RGB through the frozen backbone (feature map pooled to PxP), the depth pooled to SxS and
  concatenated, centred and scaled by one factor per group so the depth is in the features'
  range (rarbot.align.train.input_stats), an MLP to the 7 outputs. Random init, recorded as
  weights_random, when no weights are on disk (no downloads here).

Preprocessing (uint8 -> float, depth statistics) and de-normalisation of the twist live inside
the exported module, so the C++ runtime feeds raw observations: forward(rgb u8[B,H,W,3],
depth f32[B,H,W]) -> (twist f32[B,6], gripper f32[B,1]), manifest kind "policy"
(docs/architecture.md). The frames: the first `demos_per_object` demonstrations of each object
(buffer order) and the segment BCConfig.segment says (load_frame_data)."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import inspect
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
CURVE_CSV = "curve.csv"
CURVE_PNG = "learning_curve.png"
CHECKPOINT_NAME = "checkpoint.pt"
COMPACT = "compact-cnn"
FROZEN_BACKBONES = ("resnet18-frozen", "resnet50-frozen", "efficientnet-lite0-frozen")
# "auto": "all" when every training demonstration has approach frames, else "trajectory"
SEGMENTS = ("auto", "all", "trajectory")
# the optional approach group of a demonstration file (helper "data"; start pose -> b^W)
APPROACH_RGB = getattr(C, "APPROACH_RGB", "approach/rgb")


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
    # "compact-cnn" (from scratch) or one of FROZEN_BACKBONES (the paper's frozen features)
    backbone: str = COMPACT
    weights: str | None = None  # torchvision-format file for a frozen ResNet (None: registry)
    feature_pool: int = 2  # frozen: the last feature map average-pooled to P x P
    depth_size: int = 16  # frozen: the depth pooled to S x S, concatenated to the features
    feature_batch_size: int = 64  # frozen: frames per batch when encoding them once
    segment: str = "auto"  # one of SEGMENTS: which frames of each demonstration
    num_threads: int = 2  # torch.set_num_threads while training (2 cores shared here)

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
        compact = self.backbone == COMPACT
        checks = (
            ("image_size", self.image_size >= 8, ">= 8"),
            # input_size: the compact CNN's (a frozen backbone sees image_size)
            (
                "input_size",
                not compact or 1 <= self.input_size <= self.image_size,
                "in 1..image_size",
            ),
            (
                "input_size",
                not compact or self.image_size % self.input_size == 0,
                "a divisor of image_size",
            ),
            ("channels", len(self.channels) >= 1 and min(self.channels) >= 1, "positive widths"),
            ("hidden", self.hidden >= 1, ">= 1"),
            ("steps", self.steps >= 1, ">= 1"),
            ("batch_size", self.batch_size >= 1, ">= 1"),
            ("lr", self.lr > 0, "> 0"),
            ("val_fraction", 0 <= self.val_fraction < 1, "in [0, 1)"),
            (
                "backbone",
                self.backbone in (COMPACT, *FROZEN_BACKBONES),
                f"one of {(COMPACT, *FROZEN_BACKBONES)}",
            ),
            ("feature_pool", self.feature_pool >= 1, ">= 1"),
            ("depth_size", self.depth_size >= 1, ">= 1"),
            ("feature_batch_size", self.feature_batch_size >= 1, ">= 1"),
            ("segment", self.segment in SEGMENTS, f"one of {SEGMENTS}"),
            ("num_threads", self.num_threads >= 1, ">= 1"),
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


class PolicyModule(nn.Module):
    """The policy contract: raw() gives the 7 outputs before de-normalisation (normalised twist,
    gripper logit); forward() de-normalises them."""

    def __init__(self, stats: dict[str, np.ndarray]):
        super().__init__()
        self.register_buffer(
            "twist_mean", torch.as_tensor(stats["twist_mean"], dtype=torch.float32)
        )
        self.register_buffer("twist_std", torch.as_tensor(stats["twist_std"], dtype=torch.float32))

    def raw(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError("PolicyModule subclasses define raw")

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        y = self.raw(rgb, depth)
        return y[:, :6] * self.twist_std + self.twist_mean, torch.sigmoid(y[:, 6:7])


class BCPolicyNet(PolicyModule):
    """Compact CNN: RGB-D -> (twist [B, 6], gripper [B, 1]); raw observations in."""

    def __init__(self, cfg: BCConfig, stats: dict[str, np.ndarray]):
        super().__init__(stats)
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


class FrozenBCPolicyNet(PolicyModule):
    """The paper's BC network: the aligner's frozen image encoder (rarbot.align.model.
    FrozenImageEncoder: backbone features pooled PxP | depth pooled SxS), standardised with
    one scale per group (set_input_stats), then an MLP -> 7 outputs. Only the MLP trains."""

    def __init__(self, cfg: BCConfig, stats: dict[str, np.ndarray], encoder: nn.Module):
        super().__init__(stats)
        self.encoder = encoder
        dim = int(encoder.dim)
        self.register_buffer("in_mean", torch.zeros(dim))
        self.register_buffer("in_std", torch.ones(dim))
        self.head = nn.Sequential(
            nn.Linear(dim, cfg.hidden), nn.ReLU(inplace=True), nn.Linear(cfg.hidden, 7)
        )

    def train(self, mode: bool = True) -> FrozenBCPolicyNet:
        super().train(mode)
        self.encoder.eval()  # frozen: its BatchNorm statistics never change
        return self

    def set_input_stats(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        self.in_mean.copy_(mean)
        self.in_std.copy_(std.clamp_min(1e-6))

    def head_raw(self, features: torch.Tensor) -> torch.Tensor:
        return self.head((features - self.in_mean) / self.in_std)

    def raw(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        return self.head_raw(self.encoder(rgb, depth))


def build_policy_net(cfg: BCConfig, stats: dict[str, np.ndarray]) -> tuple[PolicyModule, dict]:
    """BCConfig -> (network, info: backbone, weights_path / weights_hash / weights_random)."""
    torch.manual_seed(cfg.seed)
    if cfg.backbone == COMPACT:
        info = {"backbone": COMPACT, "weights_path": None, "weights_hash": "trained"}
        return BCPolicyNet(cfg, stats), {**info, "weights_random": False}
    from rarbot.align.backbones import build_backbone
    from rarbot.align.model import FrozenImageEncoder

    bb = build_backbone(cfg.backbone, cfg.weights, cfg.seed)
    enc = FrozenImageEncoder(bb, cfg.feature_pool, cfg.depth_size, cfg.image_size)
    torch.manual_seed(cfg.seed + 1)
    return FrozenBCPolicyNet(cfg, stats, enc), {
        "backbone": cfg.backbone,
        "weights_path": bb.weights_path,
        "weights_hash": bb.weights_hash,
        "weights_random": bool(bb.weights_random),
    }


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
    segment: str = "trajectory"  # the frames' segment ("all": approach then trajectory)
    segment_reason: str = ""  # why (segment "auto")


def first_per_object(entries: list, n: int) -> list:
    """The first n entries of each object_id in the given (buffer) order; n = 0: all."""
    if n < 0:
        raise ValueError(f"demos_per_object: expected >= 0 (0 = all), got {n}")
    if n == 0:
        return list(entries)
    seen: dict[str, int] = {}
    out = []
    for e in entries:
        if seen.get(e.object_id, 0) < n:
            seen[e.object_id] = seen.get(e.object_id, 0) + 1
            out.append(e)
    return out


def require_frames(buffer: MemoryBuffer, entries: list) -> None:
    """Refuses (ShapeError naming the file and trajectory/rgb) a demonstration recorded without
    frames, reading only the files' layout: a check before a long training."""
    import h5py

    for e in entries:
        path = buffer.path / e.file
        with h5py.File(path, "r") as f:
            if C.TRAJ_RGB not in f:
                raise ShapeError(
                    path,
                    C.TRAJ_RGB,
                    "the wrist observation at every demonstration step (BC regresses actions "
                    "on them: collect with frames, `rarbot collect` stores them)",
                    "no frames",
                )


def supports_segments(buffer: MemoryBuffer) -> bool:
    """Whether this buffer's load_frames takes `segment` (helper "data"'s approach frames)."""
    return "segment" in inspect.signature(buffer.load_frames).parameters


def has_approach(path: Path) -> bool:
    """Whether the demonstration file holds the optional approach group (start pose -> b^W)."""
    import h5py

    with h5py.File(path, "r") as f:
        return APPROACH_RGB in f


def resolve_segment(buffer: MemoryBuffer, entries: list, segment: str) -> tuple[str, str]:
    """BCConfig.segment -> ("all" | "trajectory", why). "all" needs every demonstration's
    approach frames (refused naming the file and approach/rgb when one lacks them)."""
    if segment == "trajectory":
        return "trajectory", "asked for (config segment: trajectory)"
    missing = [e for e in entries if not has_approach(buffer.path / e.file)]
    if segment == "all":
        if missing:
            raise ShapeError(
                buffer.path / missing[0].file,
                APPROACH_RGB,
                "the approach frames (segment all: collect them with the approach segment)",
                "no approach frames",
            )
        if not supports_segments(buffer):
            raise ValueError(
                f"{buffer.path}: segment 'all': this rarbot's MemoryBuffer.load_frames has no "
                "segment argument (expected the approach-segment reader)"
            )
        return "all", "asked for (config segment: all)"
    if missing:
        return "trajectory", (
            f"auto: {len(missing)} of {len(entries)} demonstrations have no approach frames "
            f"(first: {missing[0].file})"
        )
    if not supports_segments(buffer):
        return "trajectory", "auto: load_frames cannot read the approach segment"
    return "all", "auto: every demonstration has approach frames"


def _load_segment(buffer: MemoryBuffer, name: str, segment: str):
    if supports_segments(buffer):
        return buffer.load_frames(name, segment=segment)
    return buffer.load_frames(name)  # the trajectory's frames: all there was before segments


def load_frame_data(
    buffer: MemoryBuffer,
    split: str | None = "train",
    segment: str = "trajectory",
    demos_per_object: int = 1,
) -> FrameData:
    """Every frame of the first `demos_per_object` demonstrations (0: all) of each object of
    `split` (None: every split), buffer order, with its step's action; `segment` one of
    SEGMENTS. A demonstration without frames is refused naming its file and trajectory/rgb."""
    if segment not in SEGMENTS:
        raise ValueError(f"segment: expected one of {SEGMENTS}, got {segment!r}")
    entries = [e for e in buffer.entries if split is None or e.split == split]
    if not entries:
        raise ValueError(f"{buffer.path}: no demonstrations of split {split!r} to train BC on")
    entries = first_per_object(entries, demos_per_object)
    segment, reason = resolve_segment(buffer, entries, segment)
    parts, dts = [], set()
    for k, e in enumerate(entries):
        try:
            f = _load_segment(buffer, e.name, segment)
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
        names=[e.name for e in entries],
        dt=float(parts[0][0].dt),
        segment=segment,
        segment_reason=reason,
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


@torch.no_grad()
def encode_frames(
    net: FrozenBCPolicyNet, data: FrameData, batch: int, progress: bool
) -> torch.Tensor:
    """The frozen encoder's features of every frame [N, D], computed once (it never trains)."""
    net.eval()
    n = len(data.twist)
    out = [
        net.encoder(
            torch.from_numpy(data.rgb[s : s + batch]), torch.from_numpy(data.depth[s : s + batch])
        )
        for s in tqdm(range(0, n, batch), desc="encode frames", disable=not progress, leave=False)
    ]
    return torch.cat(out)


def plot_curve(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    steps = [r["step"] for r in rows]
    ax.plot(steps, [r["train_loss"] for r in rows], label="train")
    val = [(r["step"], r["val_loss"]) for r in rows if r["val_loss"] is not None]
    if val:
        ax.plot(*zip(*val, strict=True), label="validation (held-out frames)")
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss (twist MSE normalised + gripper BCE)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def train_bc(
    buffer: MemoryBuffer,
    cfg: BCConfig,
    out_dir: str | Path,
    progress: bool = True,
    demos_per_object: int = 1,
    method: str = "bc",
) -> tuple[PolicyModule, dict]:
    """Trains BC on the buffer's training frames (the first `demos_per_object` demonstrations of
    each object, 0: all; cfg.segment); writes the learning curve (curve.csv,
    learning_curve.png) and the checkpoint (checkpoint.pt) into out_dir. `method` is the
    manifest's policy.method ("bc", or "bc-guapo" for its last-inch policy). Returns
    (network, info)."""
    cfg.validate()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = load_frame_data(buffer, "train", cfg.segment, demos_per_object)
    h, w = data.rgb.shape[1:3]
    if (h, w) != (cfg.image_size, cfg.image_size):
        raise ValueError(
            f"{buffer.path}: frames of {h}x{w}; the config's image_size is {cfg.image_size} "
            f"(expected the buffer's size)"
        )
    torch.set_num_threads(cfg.num_threads)
    rng = np.random.default_rng(cfg.seed)
    n = len(data.twist)
    val = rng.random(n) < cfg.val_fraction
    train_idx, val_idx = np.flatnonzero(~val), np.flatnonzero(val)
    stats = frame_stats(data)
    net, built = build_policy_net(cfg, stats)
    frozen = isinstance(net, FrozenBCPolicyNet)
    if frozen:
        from rarbot.align.train import input_stats

        feats = encode_frames(net, data, cfg.feature_batch_size, progress)
        # one scale for the backbone's features, one for the depth: the depth in their range
        net.set_input_stats(*input_stats(feats[train_idx], net.encoder.dim - cfg.depth_size**2))
    params = [p for p in net.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps)
    tmean, tstd = torch.as_tensor(stats["twist_mean"]), torch.as_tensor(stats["twist_std"])

    def raw_of(idx: np.ndarray) -> torch.Tensor:
        if frozen:
            return net.head_raw(feats[idx])
        return net.raw(torch.from_numpy(data.rgb[idx]), torch.from_numpy(data.depth[idx]))

    def loss_of(idx: np.ndarray) -> tuple[torch.Tensor, float, float]:
        y = raw_of(idx)
        twist = (torch.from_numpy(data.twist[idx]) - tmean) / tstd
        mse = nn.functional.mse_loss(y[:, :6], twist)
        bce = nn.functional.binary_cross_entropy_with_logits(
            y[:, 6], torch.from_numpy(data.gripper[idx])
        )
        return mse + cfg.gripper_weight * bce, float(mse.detach()), float(bce.detach())

    rows: list[dict] = []
    with (out / CURVE_CSV).open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["step", "train_loss", "train_twist_mse", "train_gripper_bce", "val_loss"])
        eval_every = max(1, cfg.steps // 20)
        bar = tqdm(range(1, cfg.steps + 1), desc=f"train-{method}", disable=not progress)
        for step in bar:
            net.train()
            idx = rng.choice(train_idx, size=min(cfg.batch_size, len(train_idx)), replace=False)
            loss, mse, bce = loss_of(idx)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            if step % eval_every == 0 or step == cfg.steps:
                val_loss = None
                if len(val_idx):
                    net.eval()
                    with torch.no_grad():
                        val_loss = float(loss_of(val_idx[:512])[0])
                train = float(loss.detach())
                rows.append({"step": step, "train_loss": train, "val_loss": val_loss})
                writer.writerow(
                    [
                        step,
                        f"{train:.5f}",
                        f"{mse:.5f}",
                        f"{bce:.5f}",
                        "" if val_loss is None else f"{val_loss:.5f}",
                    ]
                )
                fh.flush()  # a curve that survives an interrupted run
                bar.set_postfix(loss=f"{train:.4f}")
        bar.close()
    net.eval()
    info = {
        "method": method,
        "frames": int(n),
        "train_frames": int(len(train_idx)),
        "val_frames": int(len(val_idx)),
        "demos": data.names,
        "demos_per_object": int(demos_per_object),
        "segment": data.segment,
        "segment_reason": data.segment_reason,
        "dt": data.dt,
        "buffer": str(buffer.path),
        "final_train_loss": rows[-1]["train_loss"],
        "final_val_loss": rows[-1]["val_loss"],
        **built,
    }
    random = " (RANDOM frozen weights)" if built["weights_random"] else ""
    plot_curve(rows, out / CURVE_PNG, f"{method}: {cfg.name}, {cfg.backbone}{random}")
    torch.save(
        {"state": net.state_dict(), "config": cfg.to_dict(), "stats": stats, "info": info},
        out / CHECKPOINT_NAME,
    )
    return net, info


def export_bc(net: PolicyModule, cfg: BCConfig, info: dict, out_dir: str | Path) -> Path:
    """Writes <out>/model.ts and <out>/manifest.json (kind "policy", policy.method
    info["method"]), after checking the TorchScript module (saved and reloaded) against the
    eager one; returns the manifest path."""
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
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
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
        "policy": {"method": info.get("method", "bc"), "dt": info["dt"]},
        "backbone": info.get("backbone", cfg.backbone),
        "weights_random": bool(info.get("weights_random", False)),
        "weights_hash": info.get("weights_hash", "trained"),
        "segment": info.get("segment", "trajectory"),
        "demos_per_object": info.get("demos_per_object", 1),
        "parity_max_abs_err": err,
        "training": info,
        "config": cfg.to_dict(),
    }
    path = out / C.MODEL_MANIFEST_NAME
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path
