"""Retrieval accuracy of encoders (paper Fig. 5): CSV, bar chart and gallery PNGs."""

from __future__ import annotations

import argparse
from pathlib import Path

from rarbot.retrieval.cli import add_weights_argument, open_buffer, parse_weights_map


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True, help="memory buffer of training demonstrations")
    parser.add_argument("--queries", required=True, help="buffer of unseen objects (intra / inter)")
    parser.add_argument(
        "--encoders", default="dino_vits16,colour_shape", help="comma-separated registry names"
    )
    add_weights_argument(parser, many=True)
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--batch-size", type=int, default=32)


def main(args: argparse.Namespace) -> int:
    from rarbot.retrieval.evaluate import run_evaluation

    encoders = [e.strip() for e in args.encoders.split(",") if e.strip()]
    accs, _ = run_evaluation(
        open_buffer(args.buffer),
        open_buffer(args.queries),
        encoders,
        args.out,
        weights=parse_weights_map(args.weights),
        batch_size=args.batch_size,
    )
    for a in accs:
        print(
            f"{a.encoder:<22} {a.split:<6} same-{a.criterion:<5} accuracy {a.accuracy:.3f} "
            f"[{a.ci_low:.3f}, {a.ci_high:.3f}] n={a.n} objects={a.objects}"
        )
    print(
        f"wrote {args.out}/retrieval_accuracy.csv, queries.csv, confusion.csv, "
        f"retrieval_accuracy.png, retrieval_gallery.png"
    )
    return 0
