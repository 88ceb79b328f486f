"""The franka parts of ``rarbot robot``: the serve arguments of ``--driver franka`` and the
``franka-sim`` subcommand. ``rarbot/robots/cli.py`` calls ``add_franka_serve_arguments``,
``make_franka_driver_from_args`` and ``add_franka_sim_command``; nothing here imports franky
until a franka driver is made."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from rarbot.robots.franka import _ipc

SCENE_SERVER = Path(__file__).resolve().parent / "scene_server.py"
CAMERAS = ("sim", "realsense", "none")

FRANKA_SIM_DOC = """Starts the simulated FR3 scene: franky-sim's MuJoCo FR3 speaking the libfranka
protocol on --hostname, with rarbot's table, one object (a catalog name or a user spec .json)
and an RGB-D camera on the hand at rarbot's wrist offset, served on --camera-port.

    rarbot robot franka-sim --object can_train_0
    rarbot robot serve --driver franka --robot-ip 127.0.0.1 --camera sim

prints "rarbot robot franka-sim: robot HOST, camera 127.0.0.1:PORT, object NAME" once both
listen, and runs until SIGINT / SIGTERM. The scene runs in a process that never loads
rarbot._core (franky-sim brings its own MuJoCo): this command computes the object's MJCF
with rarbot, writes it to a JSON file and replaces itself with the scene process."""


def add_franka_serve_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``rarbot robot serve --driver franka`` arguments (prefixed "franka:")."""
    g = parser.add_argument_group("franka (--driver franka)")
    g.add_argument("--robot-ip", help="franka: FCI address of the arm (franky-sim: 127.0.0.1)")
    g.add_argument(
        "--camera",
        choices=CAMERAS,
        default=None,
        help="franka: wrist camera: sim (the franka-sim scene's), realsense, none (required)",
    )
    g.add_argument(
        "--camera-address",
        default=f"127.0.0.1:{_ipc.DEFAULT_CAMERA_PORT}",
        help="franka: the franka-sim scene's camera HOST:PORT (--camera sim)",
    )
    g.add_argument("--realsense-serial", default="", help="franka: RealSense serial (default any)")
    g.add_argument(
        "--realsense-size",
        type=int,
        nargs=2,
        metavar=("W", "H"),
        default=(640, 480),
        help="franka: RealSense stream size (default 640 480)",
    )
    g.add_argument(
        "--camera-offset",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=None,
        help="franka: optical centre in rarbot's E frame, metres (RealSense; sim: the scene's)",
    )
    g.add_argument(
        "--realtime-kernel",
        action="store_true",
        help="franka: require a real-time kernel (libfranka RealtimeConfig.Enforce)",
    )
    g.add_argument(
        "--dynamics-factor",
        type=float,
        default=None,
        help="franka: franky relative dynamics factor of blocking moves (default 0.15)",
    )
    g.add_argument(
        "--base-in-world",
        type=float,
        nargs=4,
        metavar=("X", "Y", "Z", "YAW"),
        default=None,
        help="franka: the arm's base in rarbot's world (default: the scene's, or the base frame)",
    )
    g.add_argument(
        "--franka-workspace",
        type=float,
        nargs=6,
        metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
        default=None,
        help="franka: workspace box in the world (default: the scene's; real arm: none)",
    )


def make_franka_driver_from_args(args: argparse.Namespace) -> Any:
    """A FrankaDriver, connected, from the serve arguments; SystemExit naming the bad one."""
    from rarbot.robots.franka.driver import FrankaConfig, FrankaError, make_franka_driver

    where = "rarbot robot serve --driver franka"
    if not args.robot_ip:
        raise SystemExit(f"{where}: --robot-ip: missing (the arm's FCI address, or 127.0.0.1)")
    if args.camera is None:
        raise SystemExit(f"{where}: --camera: missing (expected one of {CAMERAS})")
    config = FrankaConfig(robot_ip=args.robot_ip, realtime_kernel=args.realtime_kernel)
    if args.dynamics_factor is not None:
        config.dynamics_factor = args.dynamics_factor
    if args.base_in_world is not None:
        config.base_in_world = tuple(args.base_in_world)
    if args.franka_workspace is not None:
        w = args.franka_workspace
        config.workspace_min, config.workspace_max = tuple(w[:3]), tuple(w[3:])
    try:
        camera = make_camera(args)
        driver = make_franka_driver(config, camera)
        driver.connect()
    except (FrankaError, ValueError, OSError, ImportError) as exc:
        raise SystemExit(f"{where}: {exc}") from exc
    return driver


def make_camera(args: argparse.Namespace) -> Any:
    from rarbot.robots.franka import cameras

    if args.camera == "sim":
        return cameras.SimWristCamera(args.camera_address)
    if args.camera == "realsense":
        w, h = args.realsense_size
        offset = tuple(args.camera_offset) if args.camera_offset else (0.0, 0.0, 0.0)
        return cameras.RealSenseCamera(
            cameras.RealSenseConfig(
                serial=args.realsense_serial, width=w, height=h, offset_in_e=offset
            )
        )
    return None


def add_franka_sim_command(sub: Any) -> None:
    """Registers ``rarbot robot franka-sim`` on the ``rarbot robot`` subparsers."""
    p = sub.add_parser(
        "franka-sim",
        help="start the simulated FR3 scene (franky-sim + table + object + wrist camera)",
        description=FRANKA_SIM_DOC,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--object", required=True, help="catalog object name or a user spec .json")
    p.add_argument("--catalog-seed", type=int, default=0, help="catalog seed (default 0)")
    p.add_argument(
        "--hostname",
        default="127.0.0.1",
        help="address of the simulated FCI (libfranka TCP 1337, gripper 1338); any 127.x.y.z",
    )
    p.add_argument(
        "--camera-port",
        type=int,
        default=_ipc.DEFAULT_CAMERA_PORT,
        help=f"loopback port of the wrist camera (default {_ipc.DEFAULT_CAMERA_PORT}; 0: any)",
    )
    p.add_argument(
        "--placements",
        type=int,
        default=200,
        help="seeds whose placements come from rarbot's simulator (default 200)",
    )
    p.add_argument(
        "--placement-seeds",
        type=int,
        nargs="+",
        default=(),
        metavar="SEED",
        help="further seeds whose placements come from rarbot's simulator (e.g. a deployment's "
        "episode seeds, base + 1000003 k)",
    )
    p.add_argument(
        "--realtime",
        type=float,
        default=1.0,
        help="1: physics at most at wall-clock speed (default); 0: as fast as the CPU allows",
    )
    p.add_argument("--gl", choices=("egl", "osmesa"), default=None, help="$MUJOCO_GL or egl")
    p.add_argument("--spec-out", type=Path, default=None, help="keep the scene JSON here")
    p.set_defaults(_robot_main=franka_sim_main)


def franka_sim_main(args: argparse.Namespace) -> int:
    from rarbot.robots.franka.scene_spec import build_scene_spec, write_scene_spec

    where = "rarbot robot franka-sim"
    if args.placements < 0:
        raise SystemExit(f"{where}: --placements: expected >= 0, got {args.placements}")
    try:
        spec = build_scene_spec(
            args.object, args.catalog_seed, args.placements, extra_seeds=tuple(args.placement_seeds)
        )
    except (IndexError, KeyError, ValueError, OSError, RuntimeError) as exc:
        raise SystemExit(f"{where}: --object {args.object}: {exc}") from exc
    if args.spec_out is not None:
        path = args.spec_out
    else:
        fd, name = tempfile.mkstemp(prefix="rarbot_franka_scene_", suffix=".json")
        os.close(fd)
        path = Path(name)
    write_scene_spec(spec, path)
    argv = [
        sys.executable,
        str(SCENE_SERVER),
        "--spec",
        str(path),
        "--hostname",
        args.hostname,
        "--camera-port",
        str(args.camera_port),
        "--realtime",
        str(args.realtime),
    ]
    if args.gl:
        argv += ["--gl", args.gl]
    if args.spec_out is None:
        argv.append("--delete-spec")
    sys.stdout.flush()
    sys.stderr.flush()
    # exec, not a child: the scene process starts from a fresh interpreter (no rarbot._core,
    # hence no second MuJoCo) and keeps this PID, so signals and `kill` reach it directly.
    os.execv(sys.executable, argv)
    return 0  # not reached
