"""Train the contrastive_rgbd encoder self-supervised on a buffer's own observations."""

from __future__ import annotations

import argparse
from pathlib import Path

from rarbot.retrieval.cli import open_buffer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True)
    parser.add_argument("--out", required=True, type=Path, help="e.g. models/enc_contrastive")
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--demos-per-batch", type=int, default=16)
    parser.add_argument("--split", default="train", help="demonstrations to train on ('' = all)")
    parser.add_argument("--no-export", action="store_true", help="skip the TorchScript export")


def main(args: argparse.Namespace) -> int:
    from rarbot.retrieval.export import export_encoder
    from rarbot.retrieval.train import TrainConfig, train_contrastive

    ckpt = train_contrastive(
        open_buffer(args.buffer),
        args.out,
        TrainConfig(steps=args.steps, demos_per_batch=args.demos_per_batch, split=args.split),
    )
    print(f"wrote {ckpt}")
    if not args.no_export:
        print(f"wrote {export_encoder('contrastive_rgbd', args.out, weights=ckpt)}")
    return 0
