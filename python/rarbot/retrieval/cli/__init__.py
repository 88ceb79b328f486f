"""CLI verbs of rarbot.retrieval: extract-features, eval-retrieval, export-encoder, train-encoder."""

from __future__ import annotations

import argparse
from pathlib import Path


def open_buffer(path: str | Path):
    """Opens an existing memory buffer directory with rarbot.buffer."""
    from rarbot.buffer import MemoryBuffer

    return MemoryBuffer.open(Path(path))


def add_weights_argument(parser: argparse.ArgumentParser, many: bool = False) -> None:
    if many:
        parser.add_argument(
            "--weights",
            default="",
            help="per encoder: NAME=official|PATH[,NAME=...]; "
            "encoders not named use random init (their hash says so)",
        )
    else:
        parser.add_argument(
            "--weights",
            default=None,
            help="'official' (the registry's file, see "
            "`rarbot weights list`), a file, or omitted for random init",
        )


def parse_weights_map(text: str) -> dict[str, str]:
    out = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        if "=" not in part:
            raise SystemExit(f"--weights: expected NAME=official|PATH, got {part!r}")
        k, v = part.split("=", 1)
        out[k.strip()] = v.strip()
    return out
