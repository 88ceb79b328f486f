"""Export an encoder to TorchScript + manifest for the C++ runtime (models/<name>/)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rarbot.retrieval.cli import add_weights_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--encoder", default="dino_vits16")
    add_weights_argument(parser)
    parser.add_argument("--out", type=Path, default=None, help="default models/enc_<encoder>")
    from rarbot.align.export_cli import add_aoti_arguments

    add_aoti_arguments(parser)


def main(args: argparse.Namespace) -> int:
    from rarbot.retrieval.export import export_encoder

    out = args.out or Path("models") / f"enc_{args.encoder}"
    path = export_encoder(
        args.encoder, out, weights=args.weights, aoti=args.aoti, aoti_threads=args.aoti_threads
    )
    print(f"wrote {path}")
    return 0
