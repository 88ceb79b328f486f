"""Self-supervised collection (Algorithm 1).

On any robot, by real motion, for a taught demonstration:
    rarbot collect --robot R --memory DIR --demo NAME --observations N [--radius 0.04] [--resume]
Chunks are staged under DIR/staging/NAME/ as they are observed: a crash or Ctrl-C loses at most
the chunk in progress, and --resume continues the same plan. The arm returns to the bottleneck
every --check-every poses to check the object has not moved, and at the end.

The simulator's fast kinematic path, with its scripted expert's demonstrations (what `make
demo` uses; the gripper pose is set directly, no physics step):
    rarbot collect --out BUFFER [--split train | --objects NAME ...] [--observations 1000]"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rarbot.constants import OBJECTS_HELP
from rarbot.robots.open import add_robot_arguments, open_robot, spec_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser, required=False)
    parser.add_argument("--memory", type=Path, help="--robot: the memory holding the taught demo")
    parser.add_argument("--demo", help="--robot: the taught demonstration (demo or object name)")
    parser.add_argument("--observations", type=int, default=1000, help="I, observations per object")
    parser.add_argument("--seed", type=int, default=0, help="visited poses (and kinematic: scene)")
    parser.add_argument("--radius", type=float, default=0.04, help="--robot: near poses' sigma (m)")
    parser.add_argument(
        "--max-height", type=float, default=0.70, help="--robot: m above the surface"
    )
    parser.add_argument(
        "--chunk", type=int, default=50, help="--robot: observations per staged file"
    )
    parser.add_argument(
        "--settle", type=float, default=0.2, help="--robot: still s before observing"
    )
    parser.add_argument("--check-every", type=int, default=100, help="--robot: object check period")
    parser.add_argument("--moved-mm", type=float, default=10.0, help="--robot: object-moved limit")
    parser.add_argument(
        "--max-failed-moves",
        type=int,
        default=None,
        help="--robot: unreachable poses skipped before the collection stops (default: a quarter "
        "of --observations, at least 50)",
    )
    parser.add_argument(
        "--resume", action="store_true", help="--robot: continue a staged collection"
    )
    parser.add_argument(
        "--restart", action="store_true", help="--robot: discard a staged collection"
    )
    parser.add_argument("--json", type=Path, default=None, help="--robot: write the report here")
    # the kinematic path
    parser.add_argument("--out", help="kinematic: buffer directory (created when missing)")
    parser.add_argument("--split", choices=("train", "intra", "inter"), default="train")
    parser.add_argument(
        "--objects",
        nargs="*",
        default=None,
        help=f"kinematic: {OBJECTS_HELP}",
    )
    parser.add_argument(
        "--no-frames",
        dest="frames",
        action="store_false",
        help="kinematic: do not store the wrist view at every demonstration step, nor the "
        "approach from the start pose (BC / VINN data)",
    )
    parser.add_argument(
        "--demos-per-object",
        type=int,
        default=1,
        metavar="N",
        help="kinematic: N demonstrations of each object from N placements of --seed (the first "
        "is the placement of --seed itself), each with its own --observations",
    )


def main(args: argparse.Namespace) -> int:
    if args.robot is None:
        if not args.out:
            print(
                "rarbot collect: give --robot R --memory DIR --demo NAME (real motion) or "
                "--out BUFFER (the simulator's kinematic path)",
                file=sys.stderr,
            )
            return 2
        from rarbot.sim import collect as kinematic

        return kinematic.main(args)
    if args.memory is None or args.demo is None:
        print("rarbot collect: --robot needs --memory DIR and --demo NAME", file=sys.stderr)
        return 2
    from tqdm import tqdm

    from rarbot.teach.collect import CollectConfig, CollectError, collect_by_motion, report_dict

    config = CollectConfig(
        observations=args.observations,
        seed=args.seed,
        chunk=args.chunk,
        settle_s=args.settle,
        check_every=args.check_every,
        moved_threshold_m=args.moved_mm / 1000.0,
        max_failed_moves=args.max_failed_moves,
        near_sigma_xy=args.radius,
        max_height=args.max_height,
    )
    try:
        config.validate()
        robot = open_robot(spec_from_args(args))
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot collect: {exc}", file=sys.stderr)
        return 2
    bar = tqdm(total=args.observations, desc=f"collect {args.demo}", unit="obs")

    def on_progress(done: int, total: int) -> None:
        bar.update(done - bar.n)

    try:
        report = collect_by_motion(
            robot, args.memory, args.demo, config, args.resume, args.restart, on_progress
        )
    except KeyboardInterrupt:
        bar.close()
        print(
            "\nrarbot collect: interrupted; what was observed is staged: --resume continues",
            file=sys.stderr,
        )
        return 130
    except (CollectError, ValueError, RuntimeError, OSError) as exc:
        bar.close()
        print(f"rarbot collect: {exc}", file=sys.stderr)
        return 2
    finally:
        robot.disconnect()
    bar.close()
    if args.json:
        args.json.write_text(json.dumps(report_dict(report), indent=1))
    print(
        f"rarbot collect: {report.object_id}: {report.observations} observations "
        f"({report.skipped} poses skipped, {report.resumed_from} from before) in "
        f"{report.seconds:.1f} s ({report.observations_per_second:.2f} obs/s); settle error "
        f"<= {report.max_settle_error_mm:.2f} mm; memory demo {report.demo}",
        flush=True,
    )
    return 0
