"""Train the alignment network on a memory buffer and export it (TorchScript + manifest)."""

from __future__ import annotations

import argparse
import json

from rarbot.align.config import BACKBONES, AlignConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True, help="memory buffer directory")
    parser.add_argument("--config", help="training/configs/align_<name>.yaml (defaults if omitted)")
    parser.add_argument("--out", required=True, help="output model directory, e.g. models/<name>")
    parser.add_argument("--backbone", choices=BACKBONES, help="override model.backbone")
    parser.add_argument("--weights", help="torchvision-format weights for a frozen backbone")
    parser.add_argument("--epochs", type=int, help="override train.epochs")
    parser.add_argument("--seed", type=int, help="override train.seed")
    parser.add_argument("--no-export", action="store_true", help="checkpoint only, no TorchScript")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def config_from_args(args: argparse.Namespace) -> AlignConfig:
    cfg = AlignConfig.load(args.config) if args.config else AlignConfig()
    if args.backbone:
        cfg.model.backbone = args.backbone
    if args.weights:
        cfg.model.weights = args.weights
    if args.epochs is not None:
        cfg.train.epochs = args.epochs
    if args.seed is not None:
        cfg.train.seed = args.seed
    cfg.validate()
    return cfg


def main(args: argparse.Namespace) -> int:
    from rarbot.align.train import train_alignment

    cfg = config_from_args(args)
    res = train_alignment(
        args.buffer, cfg, args.out, progress=not args.quiet, export=not args.no_export
    )
    m = res.metrics
    print(
        json.dumps(
            {
                k: m[k]
                for k in (
                    "name",
                    "backbone",
                    "weights_random",
                    "epochs_run",
                    "train_seconds",
                    "val_pose",
                    "val_object",
                )
            },
            indent=2,
        )
    )
    if res.manifest:
        print(f"exported {res.manifest}")
    return 0
