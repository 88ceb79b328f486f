"""Closed-loop alignment in simulation (Algorithm 2): success within 5 mm / 2 degrees of b^W
(of its nearest equivalent, for a rotationally symmetric object)."""

from __future__ import annotations

import argparse
import json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from rarbot import _core

    parser.add_argument("--model", required=True, help="models/<name> (manifest.json + model.ts)")
    parser.add_argument("--buffer", required=True, help="memory buffer with the demonstrations")
    parser.add_argument("--splits", nargs="+", default=["train", "intra"])
    parser.add_argument(
        "--trials", type=int, default=10, help="object placements per demonstration"
    )
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument(
        "--max-iterations",
        type=int,
        default=_core.AlignConfig().max_iterations,
        help="default: the C++ runtime's (AlignConfig)",
    )
    parser.add_argument(
        "--objects", nargs="*", default=None, help="only these object ids or classes (default: all)"
    )
    parser.add_argument(
        "--refine",
        action="store_true",
        help="after the network's stop, refine by image registration (the runtime's "
        "AlignConfig.refine); the summary also gives the network's own success on the same trials",
    )
    parser.add_argument(
        "--out", help="write the summary JSON here (and the error plot next to it, as .png)"
    )


def main(args: argparse.Namespace) -> int:
    from rarbot.align.evaluate import evaluate_in_sim

    res = evaluate_in_sim(
        args.model,
        args.buffer,
        tuple(args.splits),
        args.trials,
        args.seed,
        args.max_iterations,
        objects=tuple(args.objects) if args.objects else None,
        refine=args.refine,
    )
    text = json.dumps(res, indent=2)
    print(json.dumps({k: v for k, v in res.items() if k != "trials"}, indent=2))
    if args.out:
        from pathlib import Path

        from rarbot.align.plots import plot_closed_loop

        out = Path(args.out)
        out.write_text(text + "\n")
        plot_closed_loop(res, out.with_suffix(".png"))
        print(f"wrote {out} and {out.with_suffix('.png')}")
    return 0
