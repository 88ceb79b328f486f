"""Inspect and check a memory buffer: one line per demonstration, feature keys, problems.

    rarbot buffer-info <buffer dir> [--verify] [--skip-invalid]

Exits 1 when a listed demonstration is missing or damaged (with --skip-invalid: lists them).
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from rarbot.buffer.errors import BufferError
from rarbot.buffer.memory_buffer import MemoryBuffer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, help="buffer directory")
    parser.add_argument(
        "--verify", action="store_true", help="also hash every file against the manifest sha256"
    )
    parser.add_argument(
        "--skip-invalid",
        action="store_true",
        help="report damaged demonstrations instead of stopping",
    )


def describe(buffer: MemoryBuffer) -> str:
    lines = [f"{buffer.path}: {len(buffer)} demonstrations"]
    for e in buffer.entries:
        lines.append(
            f"  {e.name}  {e.split:5s} {e.task:12s} {e.object_class:12s} {e.object_id:20s} I={e.num_observations:<4d} {e.image_height}x{e.image_width}"
        )
    splits = Counter(e.split for e in buffer.entries)
    lines.append("splits: " + (", ".join(f"{k}={v}" for k, v in sorted(splits.items())) or "none"))
    lines.append("features: " + (", ".join(buffer.feature_keys()) or "none"))
    for f, reason in buffer.invalid:
        lines.append(f"INVALID {f}: {reason}")
    for f in buffer.ignored:
        lines.append(f"ignored (not in the manifest): {f}")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    try:
        buffer = MemoryBuffer.open(args.path, skip_invalid=args.skip_invalid, verify=args.verify)
    except BufferError as exc:
        print(f"error: {exc}")
        return 1
    print(describe(buffer))
    return 1 if buffer.invalid else 0
