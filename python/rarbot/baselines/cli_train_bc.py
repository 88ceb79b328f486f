"""`rarbot train-bc --buffer BUFFER --out models/bc [--config training/configs/bc_compact.yaml]`:
trains the BC baseline on the buffer's demonstration frames and exports it for the C++ runtime
(rarbot-deploy --method bc --policy-model models/bc)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DEFAULT_CONFIG = "training/configs/bc_compact.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True, help="memory buffer recorded with frames")
    parser.add_argument("--out", required=True, help="model directory (model.ts, manifest.json)")
    parser.add_argument("--config", default=DEFAULT_CONFIG, help="BC config YAML")
    parser.add_argument("--steps", type=int, default=None, help="override the config's steps")
    parser.add_argument("--seed", type=int, default=None, help="override the config's seed")


def main(args: argparse.Namespace) -> int:
    from rarbot.baselines.bc import BCConfig, export_bc, train_bc
    from rarbot.buffer import BufferError, MemoryBuffer

    try:
        cfg = BCConfig.from_yaml(args.config)
        if args.steps is not None:
            cfg.steps = args.steps
        if args.seed is not None:
            cfg.seed = args.seed
        buffer = MemoryBuffer.open(Path(args.buffer))
        net, info = train_bc(buffer, cfg, args.out)
        manifest = export_bc(net, cfg, info, args.out)
    except (BufferError, ValueError, OSError) as exc:
        print(f"rarbot train-bc: {exc}", file=sys.stderr)
        return 2
    print(f"BC on {info['train_frames']} frames of {len(info['demos'])} demos -> {manifest}")
    return 0
