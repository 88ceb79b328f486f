"""Training-step time of the compact alignment network on this CPU, float32 against bfloat16.

One step = forward, MSE, backward and AdamW on a batch of stacked live + goal RGB-D inputs at
the network's input size (the images are pre-pooled in training). The reference is the float32
step measured in the same run (train.precision fp32); bf16 is train.precision bf16, the forward
autocast to bfloat16. Rounds alternate between the two and the medians are reported, since the
machines are shared and noisy. Without native bfloat16 (train.native_bf16) it is emulated, and
the ratio says so."""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

from rarbot.align.config import AlignConfig
from rarbot.align.model import build_network
from rarbot.align.train import bf16_autocast, native_bf16
from rarbot.bench.cpu import print_cpu

DEFAULT_CONFIG = "training/configs/align_compact.yaml"


def make_step(cfg: AlignConfig, batch: int, bf16: bool):
    """A closure running one training step of cfg's network on random inputs."""
    net, _ = build_network(cfg)
    net.train()
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    size = cfg.model.input_size or cfg.image_size
    x = torch.randn(batch, 8, size, size)

    def step() -> None:
        with bf16_autocast(bf16):
            y = net.forward_stacked(x)
        loss = y.float().pow(2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    return step


def _seconds(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m rarbot.bench.align_train_bench", description=__doc__
    )
    p.add_argument("--config", default=DEFAULT_CONFIG)
    p.add_argument("--batch", type=int, default=None, help="default: the config's batch size")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=5, help="steps per round and precision")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    cpu = print_cpu("align_train_bench")
    cfg = AlignConfig.load(args.config)
    if cfg.model.backbone != "compact-cnn":
        raise SystemExit(f"{args.config}: model.backbone: expected compact-cnn")
    batch = args.batch or cfg.train.batch_size
    torch.set_num_threads(min(cfg.train.num_threads, 2))
    steps = {"fp32": make_step(cfg, batch, False), "bf16": make_step(cfg, batch, True)}
    for fn in steps.values():  # warm-up (oneDNN picks its kernels on the first calls)
        _seconds(fn, 2)
    times: dict[str, list[float]] = {k: [] for k in steps}
    for _ in range(args.rounds):
        for k, fn in steps.items():
            times[k].append(_seconds(fn, args.steps))
    ms = {k: 1000 * statistics.median(v) for k, v in times.items()}
    native = native_bf16()
    print(
        f"{cfg.name}: batch {batch} at {cfg.model.input_size or cfg.image_size} px, "
        f"{torch.get_num_threads()} threads, native bfloat16: {native}"
    )
    print(f"reference: fp32 training step {ms['fp32']:.1f} ms (median of {args.rounds} rounds)")
    print(f"bf16 training step {ms['bf16']:.1f} ms: {ms['fp32'] / ms['bf16']:.2f}x the fp32 rate")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "align_train_bench.json").write_text(
            json.dumps(
                {"cpu": cpu, "config": args.config, "batch": batch, "native_bf16": native, "ms": ms}
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
