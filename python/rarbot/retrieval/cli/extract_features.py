"""Extract an encoder's features for every observation of a memory buffer (stored in it)."""

from __future__ import annotations

import argparse

from rarbot.retrieval.cli import add_weights_argument, open_buffer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True, help="memory buffer directory")
    parser.add_argument("--encoder", default="dino_vits16", help="registry name (rarbot.retrieval)")
    add_weights_argument(parser)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--overwrite", action="store_true")


def main(args: argparse.Namespace) -> int:
    from rarbot.retrieval.features import extract_features
    from rarbot.retrieval.registry import build_encoder

    enc = build_encoder(args.encoder, weights=args.weights)
    key = extract_features(
        open_buffer(args.buffer), enc, batch_size=args.batch_size, overwrite=args.overwrite
    )
    print(f"features {key} in {args.buffer}")
    return 0
