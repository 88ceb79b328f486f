"""Export an encoder to TorchScript + manifest for the C++ runtime (models/<name>/)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rarbot.retrieval.cli import add_weights_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--encoder", default="dino_vits16")
    add_weights_argument(parser)
    parser.add_argument("--out", type=Path, default=None, help="default models/enc_<encoder>")


def main(args: argparse.Namespace) -> int:
    from rarbot.retrieval.export import export_encoder

    out = args.out or Path("models") / f"enc_{args.encoder}"
    print(f"wrote {export_encoder(args.encoder, out, weights=args.weights)}")
    return 0
