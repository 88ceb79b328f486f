"""rarbot.robots: robot drivers outside this process.

- ``serve(driver, address)``: any ``rarbot._core.Robot`` as the gRPC service
  ``rarbot.robot.v1.Robot`` (proto/rarbot/robot/v1/robot.proto), with a dead-man;
  ``rarbot robot serve --driver sim --object NAME`` serves the simulated arm.
- ``connect("grpc://HOST:PORT")``: a remote arm as a ``rarbot._core.Robot`` (the C++ client
  ``_core.GrpcRobot``), usable wherever an in-process driver is.
"""

from __future__ import annotations

from typing import Any

from rarbot.robots.protocol import PROTOCOL_MAJOR, PROTOCOL_MINOR, PROTOCOL_VERSION
from rarbot.robots.server import RobotServer, StopEvent, serve

__all__ = [
    "PROTOCOL_MAJOR",
    "PROTOCOL_MINOR",
    "PROTOCOL_VERSION",
    "RobotServer",
    "StopEvent",
    "connect",
    "serve",
]

GRPC_SCHEME = "grpc://"


def connect(url: str, options: Any = None) -> Any:
    """A ``rarbot._core.Robot`` for `url`: "grpc://HOST:PORT" gives the C++ gRPC client
    ``_core.GrpcRobot`` (options: a ``_core.GrpcRobotOptions``, defaults when None)."""
    from rarbot import _core

    if not isinstance(url, str) or not url.startswith(GRPC_SCHEME):
        raise ValueError(f"connect: url: expected grpc://HOST:PORT, got {url!r}")
    address = url[len(GRPC_SCHEME) :]
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"connect: url: expected grpc://HOST:PORT, got {url!r}")
    if _core is None:
        raise ImportError("connect: rarbot._core is not built (run `make install`)")
    return _core.GrpcRobot(address, options if options is not None else _core.GrpcRobotOptions())
