"""Extract an encoder's features for every observation of a memory buffer, and for every frame of
the demonstrations recorded with frames (VINN's memory), stored in it."""

from __future__ import annotations

import argparse

from rarbot.retrieval.cli import add_weights_argument, open_buffer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True, help="memory buffer directory")
    parser.add_argument("--encoder", default="dino_vits16", help="registry name (rarbot.retrieval)")
    add_weights_argument(parser)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--overwrite", action="store_true")
    parser.add_argument(
        "--no-frames",
        dest="frames",
        action="store_false",
        help="skip the features of the demonstrations' frames (VINN's memory)",
    )


def main(args: argparse.Namespace) -> int:
    from rarbot.retrieval.features import extract_features, extract_frame_features
    from rarbot.retrieval.registry import build_encoder

    enc = build_encoder(args.encoder, weights=args.weights)
    buffer = open_buffer(args.buffer)
    key = extract_features(buffer, enc, batch_size=args.batch_size, overwrite=args.overwrite)
    print(f"features {key} in {args.buffer}")
    if args.frames:
        frames_key = extract_frame_features(
            buffer, enc, batch_size=args.batch_size, overwrite=args.overwrite
        )
        print(
            f"frame features {frames_key} in {args.buffer}"
            if frames_key
            else "frame features: no demonstration has frames (collected before they were recorded)"
        )
    return 0
