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
    # Wall-clock deadlines of the calls (s), as rarbot-deploy's flags: the gRPC client's, and
    # the runtime's call guard where a verb runs the runtime (deadlines()). None: the defaults.
    query_deadline_s: float | None = None
    observe_deadline_s: float | None = None
    motion_deadline_s: float | None = None
    twist_margin_s: float | None = None

    def grpc_options(self) -> Any:
        """The gRPC client's options with these deadlines (ValueError naming a bad one)."""
        from rarbot import _core

        o = _core.GrpcRobotOptions()
        for name in ("query_deadline_s", "observe_deadline_s", "motion_deadline_s"):
            if getattr(self, name) is not None:
                setattr(o, name, _positive(getattr(self, name), name))
        if self.twist_margin_s is not None:
            o.twist_margin_s = _positive(self.twist_margin_s, "twist_margin_s")
        return o

    def apply_deadlines(self, deadlines: Any) -> Any:
        """The runtime's CallDeadlines (RuntimeConfig.deadlines) with these deadlines."""
        pairs = (
            ("query_deadline_s", "query_s"),
            ("observe_deadline_s", "observe_s"),
            ("motion_deadline_s", "motion_s"),
            ("twist_margin_s", "twist_margin_s"),
        )
        for mine, theirs in pairs:
            if getattr(self, mine) is not None:
                setattr(deadlines, theirs, _positive(getattr(self, mine), mine))
        return deadlines


def _positive(value: float, name: str) -> float:
    if not (isinstance(value, (int, float)) and value > 0 and value != float("inf")):
        flag = "--" + name.removesuffix("_s").replace("_", "-")
        raise ValueError(f"{flag}: expected seconds > 0, got {value!r}")
    return float(value)


def add_robot_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """--robot and what each form needs (the same flags on every verb)."""
    parser.add_argument("--robot", required=required, help=f"the arm: {ROBOT_FORMS}")
    parser.add_argument("--object", help="--robot sim: catalog object name or user spec .json")
    parser.add_argument("--catalog-seed", type=int, default=0, help="--robot sim: catalog seed")
    parser.add_argument("--scene-seed", type=int, default=0, help="--robot sim: object placement")
    parser.add_argument("--robot-config", help="--robot plugin:...: the plugin's JSON config file")
    parser.add_argument("--gl-backend", choices=("egl", "osmesa"), default=None, help="--robot sim")
    for flag, what, default in (
        ("--query-deadline", "a query (pose, clock, gripper)", 2.0),
        ("--observe-deadline", "an observation", 5.0),
        ("--motion-deadline", "a blocking motion (move_to, move_by)", 60.0),
        ("--twist-margin", "a streamed twist beyond its dt", 1.0),
    ):
        parser.add_argument(
            flag,
            type=float,
            default=None,
            metavar="S",
            help=f"seconds {what} may take before the call counts as hung (gRPC client and the "
            f"runtime's guard; default {default:g})",
        )


def spec_from_args(args: argparse.Namespace) -> RobotSpec:
    return RobotSpec(
        url=args.robot,
        object=args.object,
        catalog_seed=args.catalog_seed,
        seed=args.scene_seed,
        config=args.robot_config,
        gl_backend=args.gl_backend,
        query_deadline_s=getattr(args, "query_deadline", None),
        observe_deadline_s=getattr(args, "observe_deadline", None),
        motion_deadline_s=getattr(args, "motion_deadline", None),
        twist_margin_s=getattr(args, "twist_margin", None),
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

        robot = connect(url, spec.grpc_options())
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
