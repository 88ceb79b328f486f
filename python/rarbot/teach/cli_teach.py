"""Teach one demonstration on an arm in teach mode:
`rarbot teach --robot R --memory DIR --name NAME --task TASK [--rate 20]`.

Guide the arm to the bottleneck pose and press Enter; demonstrate the task and press Enter
again (or the arm's button); check the printed figures and the picture (--plot), then keep,
redo or quit. Only a kept demonstration is written, atomically: Ctrl-C at any moment leaves the
memory as it was. On the simulator, --hand scripted lets the simulator's scripted hand play the
person (in process with --robot sim, through SimControl.Hand with grpc://)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rarbot.robots.open import add_robot_arguments, open_robot, spec_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    parser.add_argument("--memory", required=True, type=Path, help="memory directory (created)")
    parser.add_argument("--name", required=True, help="the object's name in the memory")
    parser.add_argument("--task", required=True, help="the task taught (e.g. grasp, pour)")
    parser.add_argument(
        "--class", dest="object_class", default="", help="object class (default: name)"
    )
    parser.add_argument("--split", default="train", choices=("train", "intra", "inter"))
    parser.add_argument("--rate", type=float, default=20.0, help="reading and replay rate (Hz)")
    parser.add_argument(
        "--symmetry",
        type=int,
        default=1,
        help="the object's rotational symmetry about its vertical axis: 1 none, n n-fold, 0 "
        "continuous (a can, a bowl)",
    )
    parser.add_argument(
        "--axis-xy",
        type=float,
        nargs=2,
        default=None,
        metavar=("X", "Y"),
        help="--symmetry: the axis in the world (m; default: under the camera at the bottleneck)",
    )
    parser.add_argument("--plot", type=Path, default=None, help="PNG of the taught trajectory")
    parser.add_argument("--replace", action="store_true", help="teach an already taught name again")
    parser.add_argument(
        "--hand",
        choices=("person", "scripted"),
        default="person",
        help="who moves the arm: a person at this terminal, or the simulator's scripted hand",
    )
    parser.add_argument(
        "--realtime-factor", type=float, default=1.0, help="--hand scripted: speed vs a person"
    )
    parser.add_argument("--json", type=Path, default=None, help="write the attempt's figures here")
    parser.add_argument(
        "--reset-seed",
        type=int,
        default=None,
        help="--hand scripted: reset the simulator to this placement before teaching again "
        "after a bad attempt (--robot sim: default --scene-seed)",
    )
    parser.add_argument(
        "--video", type=Path, default=None, help="--robot sim: record the teaching (.mp4)"
    )


def scripted_hand(robot, url: str, realtime_factor: float):
    """hand(phase) for ScriptedPerson: in process, or SimControl.Hand of a served simulator."""
    if url == "sim":
        from rarbot.robots.sim_hand import play_hand

        return lambda phase: play_hand(robot, phase, realtime_factor=realtime_factor)
    if url.startswith("grpc://"):
        import grpc

        from rarbot import _core
        from rarbot.robots.proto import robot_pb2 as pb
        from rarbot.robots.proto import robot_pb2_grpc as pb_grpc

        channel = grpc.insecure_channel(_core.grpc_address_from_url(url))
        stub = pb_grpc.SimControlStub(channel)

        def hand(phase: str):
            reply = stub.Hand(
                pb.HandRequest(phase=phase, realtime_factor=realtime_factor), timeout=600
            )
            if not reply.result.ok:
                raise RuntimeError(f"the scripted hand failed ({phase}): {reply.result.reason}")
            return reply

        return hand
    raise SystemExit(f"rarbot teach: --hand scripted needs --robot sim or grpc://, got {url}")


def main(args: argparse.Namespace) -> int:
    from rarbot.teach.session import (
        ScriptedPerson,
        TeachAborted,
        TeachConfig,
        TeachError,
        TerminalPerson,
        taught_summary,
        teach,
    )

    config = TeachConfig(
        name=args.name,
        task=args.task,
        object_class=args.object_class,
        split=args.split,
        rate_hz=args.rate,
        rotational_symmetry=args.symmetry,
        axis_xy=tuple(args.axis_xy) if args.axis_xy else None,
    )
    try:
        config.validate()
        robot = open_robot(spec_from_args(args))
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot teach: {exc}", file=sys.stderr)
        return 2
    video = None
    if args.video:
        if args.robot != "sim":
            print(
                "rarbot teach: --video needs --robot sim (the simulator's cameras)", file=sys.stderr
            )
            return 2
        from rarbot import _core

        video = _core.VideoRecorder(args.video)
        robot.record(video, 30.0)
    reset_seed = args.reset_seed
    if reset_seed is None and args.robot == "sim":
        reset_seed = args.scene_seed
    reset = (lambda: robot.reset_episode(reset_seed)) if reset_seed is not None else None
    person = (
        ScriptedPerson(scripted_hand(robot, args.robot, args.realtime_factor), reset=reset)
        if args.hand == "scripted"
        else TerminalPerson(
            button=(lambda: robot.read_teach().button) if robot.info().has("button") else None
        )
    )
    try:
        name, taught = teach(robot, args.memory, config, person, args.plot, replace=args.replace)
    except KeyboardInterrupt:
        robot.stop()
        print("\nrarbot teach: interrupted; the memory is unchanged", file=sys.stderr)
        return 130
    except TeachAborted as exc:
        print(f"rarbot teach: {exc}", file=sys.stderr)
        return 1
    except (TeachError, ValueError, RuntimeError, OSError) as exc:
        robot.stop()
        print(f"rarbot teach: {exc}", file=sys.stderr)
        return 2
    finally:
        if video is not None:
            robot.record(None)
            video.close()
        robot.disconnect()
    figures = taught_summary(taught)
    if args.json:
        args.json.write_text(json.dumps({"demo": name, **figures}, indent=1))
    print(
        f"rarbot teach: kept '{args.name}' as {name} in {args.memory} ({figures['steps']} steps, "
        f"replay within {taught.fidelity})",
        flush=True,
    )
    return 0
