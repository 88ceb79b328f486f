"""Robot drivers out of process: `rarbot robot serve` serves an arm over gRPC.

    rarbot robot serve --driver sim --object mug_train_0 --address 127.0.0.1:50051

prints "rarbot robot serve: listening on HOST:PORT (driver sim, object NAME)" once it listens,
serves until SIGINT or SIGTERM, then stops the arm and exits 0. The dead-man (--deadman-ms)
stops the arm when a moving client goes silent; its messages go to stderr."""

from __future__ import annotations

import argparse
import logging
import signal
import threading

from rarbot.robots.franka.cli import (
    add_franka_serve_arguments,
    add_franka_sim_command,
    make_franka_driver_from_args,
)
from rarbot.robots.server import DEFAULT_ADDRESS, DEFAULT_DEADMAN_MS

DRIVERS = ("sim", "franka")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="robot_command", required=True, metavar="COMMAND")
    p = sub.add_parser(
        "serve",
        help="serve a robot driver as the gRPC service rarbot.robot.v1.Robot",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--driver", choices=DRIVERS, required=True, help="which arm to serve")
    p.add_argument("--object", help="sim: catalog object name or a user spec .json (required)")
    p.add_argument("--catalog-seed", type=int, default=0, help="sim: catalog seed (default 0)")
    p.add_argument("--seed", type=int, default=0, help="sim: first episode's scene seed")
    p.add_argument(
        "--gl-backend", choices=("egl", "osmesa"), default=None, help="sim: $RARBOT_GL or egl"
    )
    p.add_argument(
        "--address",
        default=DEFAULT_ADDRESS,
        help=f"HOST:PORT to listen on, only there (default {DEFAULT_ADDRESS}; port 0: any free)",
    )
    p.add_argument(
        "--deadman-ms",
        type=int,
        default=DEFAULT_DEADMAN_MS,
        help=f"stop the arm after this long without a call while it moves (default {DEFAULT_DEADMAN_MS})",
    )
    add_franka_serve_arguments(p)
    p.set_defaults(_robot_main=_serve_main)
    add_franka_sim_command(sub)


def main(args: argparse.Namespace) -> int:
    return int(args._robot_main(args) or 0)


def _make_driver(args: argparse.Namespace):
    if args.driver == "franka":
        return make_franka_driver_from_args(args)
    if args.driver == "sim":
        if not args.object:
            raise SystemExit("rarbot robot serve: --driver sim needs --object NAME")
        from rarbot.robots.sim_driver import make_sim_driver

        try:
            return make_sim_driver(
                args.object, catalog_seed=args.catalog_seed, seed=args.seed, backend=args.gl_backend
            )
        except (IndexError, KeyError, ValueError, RuntimeError, OSError) as exc:  # name, spec
            raise SystemExit(f"rarbot robot serve: --object {args.object}: {exc}") from exc
    raise SystemExit(
        f"rarbot robot serve: --driver: expected one of {DRIVERS}, got {args.driver!r}"
    )


def _serve_main(args: argparse.Namespace) -> int:
    from rarbot.robots.server import serve

    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    if args.deadman_ms <= 0:
        raise SystemExit(f"rarbot robot serve: --deadman-ms: expected > 0, got {args.deadman_ms}")
    driver = _make_driver(args)
    stop = threading.Event()
    received: list[str] = []

    def on_signal(signum, _frame) -> None:
        received.append(signal.Signals(signum).name)
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            server = serve(driver, address=args.address, deadman_ms=args.deadman_ms)
        except (OSError, ValueError) as exc:
            raise SystemExit(f"rarbot robot serve: --address {args.address}: {exc}") from exc
        try:
            what = f"driver {args.driver}" + (f", object {args.object}" if args.object else "")
            print(f"rarbot robot serve: listening on {server.address} ({what})", flush=True)
            while not stop.wait(0.2):  # a timed wait: the handler runs between the waits
                pass
        finally:
            server.stop(grace=1.0)  # refuses new calls and stops the arm
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    print(f"rarbot robot serve: {received[0]}: stopped, arm stopped", flush=True)
    return 0
