"""Export a trained alignment checkpoint as TorchScript + manifest.json (models/<name>)."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--checkpoint", required=True, help="checkpoint.pt or the directory holding it"
    )
    parser.add_argument("--out", required=True, help="output model directory, e.g. models/<name>")
    parser.add_argument("--name", help="model name in the manifest (default: the config's name)")


def main(args: argparse.Namespace) -> int:
    from rarbot.align.export import export_checkpoint

    print(f"exported {export_checkpoint(args.checkpoint, args.out, args.name)}")
    return 0
