"""Artefacts for the C++ parity tests (tests/cpp/models): TorchScript models with manifests plus
raw inputs and the outputs Python computed for them, eager and TorchScript.

    python -m rarbot.testing.parity_fixtures OUT_DIR

writes OUT_DIR/{alignment, reversed, trained, encoder}/ (model.ts, manifest.json) and, per model,
inputs/outputs as raw little-endian files: <model>_rgb_live.u8, <model>_depth_live.f32, ...,
<model>_eager.f32, <model>_ts.f32, and a summary OUT_DIR/fixtures.json (shapes, max errors).
"""

from __future__ import annotations

import json
import sys
import tempfile
import warnings
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from rarbot import constants as C
from rarbot.align.config import AlignConfig
from rarbot.align.export import example_inputs, export_network, script_network
from rarbot.align.model import build_network
from rarbot.weights.hashing import sha256_file

SIZE = 32


class TinyEncoder(nn.Module):
    """The encoder contract: forward(rgb u8[B,H,W,3], depth f32[B,H,W]) -> f32[B,D], L2-normalised."""

    def __init__(self, dim: int = 16):
        super().__init__()
        self.conv = nn.Conv2d(4, 8, 3, stride=2, padding=1)
        self.fc = nn.Linear(8 * 4 * 4, dim)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        x = torch.cat([rgb.permute(0, 3, 1, 2).float() / 255.0, depth.unsqueeze(1)], 1)
        x = F.adaptive_avg_pool2d(torch.relu(self.conv(x)), 4).flatten(1)
        return F.normalize(self.fc(x), dim=1)


def _write(out: Path, prefix: str, tensors: dict[str, torch.Tensor]) -> None:
    for name, t in tensors.items():
        ext = "u8" if t.dtype == torch.uint8 else "f32"
        (out / f"{prefix}_{name}.{ext}").write_bytes(t.contiguous().numpy().tobytes())


def _alignment_case(out: Path, prefix: str, net, cfg, info, summary: dict) -> None:
    export_network(net, cfg, info, out / prefix, f"fixture-{prefix}", {})
    inputs = example_inputs(cfg.image_size, batch=3, seed=7)
    with torch.no_grad():
        eager = net(*inputs)
        ts = torch.jit.load(str(out / prefix / C.MODEL_ARTIFACT_NAME))(*inputs)
    names = ("rgb_live", "depth_live", "rgb_goal", "depth_goal")
    _write(out, prefix, dict(zip(names, inputs, strict=True)) | {"eager": eager, "ts": ts})
    summary[prefix] = {
        "batch": 3,
        "image_size": cfg.image_size,
        "eager_vs_ts": float((eager - ts).abs().max()),
        "output_abs_max": float(eager.abs().max()),
    }


def write_tiny_encoder(model_dir: Path) -> tuple[nn.Module, torch.jit.ScriptModule]:
    """The fixture encoder (seed 0) as model_dir/model.ts + manifest.json; (eager, scripted)."""
    torch.manual_seed(0)
    enc = TinyEncoder().eval()
    ts = script_network(enc)
    model_dir.mkdir(parents=True, exist_ok=True)
    ts.save(str(model_dir / C.MODEL_ARTIFACT_NAME))
    man = {
        "format": "rarbot.model",
        "kind": C.MODEL_KIND_ENCODER,
        "name": "fixture-encoder",
        "artifact": C.MODEL_ARTIFACT_NAME,
        "sha256": sha256_file(model_dir / C.MODEL_ARTIFACT_NAME),
        "config_hash": "fixture",
        "image_size": [SIZE, SIZE],
        "inputs": [
            {"name": "rgb", "dtype": "uint8", "shape": ["B", SIZE, SIZE, 3]},
            {"name": "depth", "dtype": "float32", "shape": ["B", SIZE, SIZE]},
        ],
        "outputs": [{"name": "embedding", "dtype": "float32", "shape": ["B", 16]}],
        "encoder": {"name": "tiny", "weights_hash": "0123456789ab", "dim": 16},
    }
    (model_dir / C.MODEL_MANIFEST_NAME).write_text(json.dumps(man, indent=2))
    return enc, ts


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    summary: dict = {}

    # 1) untrained compact network with non-trivial de-normalisation
    cfg = AlignConfig.from_dict(
        {
            "name": "fixture",
            "image_size": SIZE,
            "model": {"backbone": "compact-cnn", "compact_channels": [8, 16], "hidden": [32]},
        }
    )
    net, info = build_network(cfg)
    net.label_mean.copy_(torch.tensor([0.01, -0.02, 0.03, 0.1]))
    net.label_std.copy_(torch.tensor([0.02, 0.03, 0.04, 0.3]))
    net.eval()
    _alignment_case(out, "alignment", net, cfg, info, summary)

    # 1b) the same kind of network run both ways (model.reverse_average) and predicting in the
    # camera's frame (model.camera_frame), the cos(theta) output raised so that it turns
    # identical views by well under 90 degrees, as a trained one does
    rcfg = AlignConfig.from_dict(cfg.to_dict() | {"name": "fixture-reversed"})
    rcfg.model.reverse_average = True
    rcfg.model.camera_frame = True
    rnet, rinfo = build_network(rcfg)
    rnet.camera_xy.copy_(torch.tensor([0.01, -0.07]))
    rnet.label_mean.copy_(torch.tensor([0.01, -0.02, 0.03, 0.0]))
    rnet.label_std.copy_(torch.tensor([0.2, 0.3, 0.4, 1.0]))
    with torch.no_grad():
        rnet.head[-1].bias[4] += 3.0
    rnet.eval()
    _alignment_case(out, "reversed", rnet, rcfg, rinfo, summary)

    # 2) trained for 2 epochs on a tiny synthetic buffer, end to end through train_alignment
    from rarbot.align.train import train_alignment
    from rarbot.testing.align_scenes import write_alignment_buffer

    with tempfile.TemporaryDirectory() as tmp:
        write_alignment_buffer(
            Path(tmp) / "buf", num_train=2, num_intra=1, num_observations=8, size=SIZE
        )
        tcfg = AlignConfig.from_dict(
            {
                "name": "fixture-trained",
                "image_size": SIZE,
                # the demo recipe in miniature: pooled input, coarse + fine heads, goal swap
                "model": {
                    "backbone": "compact-cnn",
                    "compact_channels": [8, 16],
                    "hidden": [32],
                    "input_size": 16,
                    "fine_radius_m": 0.05,
                    "fine_switch_m": 0.03,
                },
                "augment": {"enabled": True, "background_swap": 0.5},
                "data": {"goal_swap_fraction": 0.25},
                "train": {"epochs": 2, "batch_size": 8},
            }
        )
        res = train_alignment(
            Path(tmp) / "buf", tcfg, out / "trained_run", progress=False, export=True
        )
    from rarbot.align.checkpoint import load_checkpoint

    tnet, tcfg2, bundle = load_checkpoint(out / "trained_run")
    _alignment_case(out, "trained", tnet, tcfg2, bundle["info"], summary)
    summary["trained"]["epochs_run"] = res.metrics["epochs_run"]

    # 3) an encoder with the retrieval contract
    enc, ts = write_tiny_encoder(out / "encoder")
    rgb, depth, _, _ = example_inputs(SIZE, batch=1, seed=3)
    with torch.no_grad():
        e = enc(rgb, depth)
        t = ts(rgb, depth)
    _write(out, "encoder", {"rgb": rgb, "depth": depth, "eager": e, "ts": t})
    summary["encoder"] = {"dim": 16, "eager_vs_ts": float((e - t).abs().max())}
    (out / "fixtures.json").write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
