"""One robot URL for every verb: ``sim`` (the simulator in this process), ``grpc://HOST:PORT``
(an arm served by ``rarbot robot serve``) or ``plugin:PATH.so`` (a C++ driver library), the
same forms ``rarbot-deploy --robot`` takes."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROBOT_FORMS = "sim, grpc://HOST:PORT or plugin:PATH.so"


@dataclass(frozen=True)
class RobotSpec:
    url: str
    object: str | None = None  # sim: catalog name or user spec .json
    catalog_seed: int = 0  # sim
    seed: int = 0  # sim: the scene's placement
    config: str | None = None  # plugin: JSON config file
    gl_backend: str | None = None  # sim


def add_robot_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """--robot and what each form needs (the same flags on every verb)."""
    parser.add_argument("--robot", required=required, help=f"the arm: {ROBOT_FORMS}")
    parser.add_argument("--object", help="--robot sim: catalog object name or user spec .json")
    parser.add_argument("--catalog-seed", type=int, default=0, help="--robot sim: catalog seed")
    parser.add_argument("--scene-seed", type=int, default=0, help="--robot sim: object placement")
    parser.add_argument("--robot-config", help="--robot plugin:...: the plugin's JSON config file")
    parser.add_argument("--gl-backend", choices=("egl", "osmesa"), default=None, help="--robot sim")


def spec_from_args(args: argparse.Namespace) -> RobotSpec:
    return RobotSpec(
        url=args.robot,
        object=args.object,
        catalog_seed=args.catalog_seed,
        seed=args.scene_seed,
        config=args.robot_config,
        gl_backend=args.gl_backend,
    )


def open_robot(spec: RobotSpec | str) -> Any:
    """The connected robot (a rarbot._core.Robot). Raises ValueError naming the URL and what was
    expected; a gRPC server that does not answer raises RuntimeError naming the address."""
    from rarbot import _core

    if isinstance(spec, str):
        spec = RobotSpec(spec)
    url = spec.url
    if url == "sim":
        if not spec.object:
            raise ValueError("--robot sim: needs --object NAME (a catalog name or a spec .json)")
        from rarbot.robots.sim_driver import make_sim_driver

        robot = make_sim_driver(
            spec.object, catalog_seed=spec.catalog_seed, seed=spec.seed, backend=spec.gl_backend
        )
    elif url.startswith("grpc://"):
        from rarbot.robots import connect

        robot = connect(url)
    elif url.startswith("plugin:"):
        library = Path(url[len("plugin:") :])
        if not library.is_file():
            raise ValueError(f"--robot {url}: no such plugin library {library}")
        robot = (
            _core.load_robot_plugin(library, Path(spec.config))
            if spec.config
            else _core.load_robot_plugin(library)
        )
    else:
        raise ValueError(f"--robot {url!r}: expected {ROBOT_FORMS}")
    robot.connect()
    return robot
