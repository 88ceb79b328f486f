"""`rarbot train-bc --buffer BUFFER --out models/bc [--config training/configs/bc_compact.yaml]
[--demos-per-object N] [--segment auto|all|trajectory]`: trains the BC baseline on the buffer's
demonstration frames and exports it for the C++ runtime (rarbot-deploy --method bc
--policy-model models/bc). training/configs/bc_resnet18.yaml is the paper's frozen backbone."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_CONFIG = "training/configs/bc_compact.yaml"


def add_demos_per_object(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--demos-per-object",
        type=int,
        default=1,
        metavar="N",
        help="train on the first N demonstrations of each object, in buffer order (0: all)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from rarbot.baselines.bc import SEGMENTS

    parser.add_argument("--buffer", required=True, help="memory buffer recorded with frames")
    parser.add_argument("--out", required=True, help="model directory (model.ts, manifest.json)")
    parser.add_argument("--config", default=DEFAULT_CONFIG, help="BC config YAML")
    parser.add_argument("--steps", type=int, default=None, help="override the config's steps")
    parser.add_argument("--seed", type=int, default=None, help="override the config's seed")
    parser.add_argument("--segment", choices=SEGMENTS, help="override the config's segment")
    parser.add_argument("--weights", help="torchvision-format weights for a frozen backbone")
    add_demos_per_object(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def main(args: argparse.Namespace) -> int:
    from rarbot.baselines.bc import BCConfig, export_bc, train_bc
    from rarbot.buffer import BufferError, MemoryBuffer

    try:
        cfg = BCConfig.from_yaml(args.config)
        for key in ("steps", "seed", "segment", "weights"):
            if getattr(args, key) is not None:
                setattr(cfg, key, getattr(args, key))
        cfg.validate(args.config)
        buffer = MemoryBuffer.open(Path(args.buffer))
        net, info = train_bc(
            buffer, cfg, args.out, not args.quiet, args.demos_per_object, method="bc"
        )
        manifest = export_bc(net, cfg, info, args.out)
    except (BufferError, ValueError, OSError) as exc:
        print(f"rarbot train-bc: {exc}", file=sys.stderr)
        return 2
    print(f"frames: segment {info['segment']!r} ({info['segment_reason']})")
    print(
        f"BC ({info['backbone']}) on {info['train_frames']} frames of {len(info['demos'])} demos "
        f"-> {manifest}"
    )
    return 0
