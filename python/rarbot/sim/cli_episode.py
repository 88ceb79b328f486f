"""Run a scripted episode (reset, view from the start pose, move to the bottleneck, return) and
record both cameras to a video: `rarbot sim episode --object NAME --video out.mp4 [--seed N]`."""

from __future__ import annotations

import argparse
import sys

from rarbot import constants
from rarbot.sim.episode import run_scripted_episode
from rarbot.sim.world import SimSetup


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--object",
        required=True,
        help="catalog object name (see `rarbot sim catalog`) or a user spec .json",
    )
    parser.add_argument("--video", default=None, help="output .mp4 (or a directory for PNG frames)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (object placement)")
    parser.add_argument("--fps", type=float, default=None, help="default: VideoConfig().fps")
    parser.add_argument(
        "--backend",
        choices=constants.SIM_GL_BACKENDS,
        default=None,
        help=f"OpenGL back-end (default: ${constants.SIM_GL_ENV} or egl)",
    )
    parser.add_argument("--image-size", type=int, default=constants.IMAGE_SIZE)
    parser.add_argument("--catalog-seed", type=int, default=0)
    parser.add_argument(
        "--dump-mjcf", default=None, help="also write the scene's MJCF to this file"
    )


def main(args: argparse.Namespace) -> int:
    setup = SimSetup(
        image_size=args.image_size, backend=args.backend or "", catalog_seed=args.catalog_seed
    )
    try:
        summary = run_scripted_episode(
            args.object, seed=args.seed, video=args.video, setup=setup, fps=args.fps
        )
    except (IndexError, KeyError, ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot sim episode: {exc}", file=sys.stderr)
        return 2
    if args.dump_mjcf:
        from rarbot.sim.world import make_world

        with open(args.dump_mjcf, "w") as f:
            f.write(make_world(args.object, None, setup).mjcf)
    print(summary.to_json())
    return 0 if not summary.failure else 1
