"""The rarbot.robot.v1 wire protocol's version, in one place (proto/rarbot/robot/v1/robot.proto).

Every reply carries it; a client refuses a server of another major version. A minor version
only adds fields, so a client of the same major version reads any minor version."""

from __future__ import annotations

PROTOCOL_MAJOR = 1
PROTOCOL_MINOR = 3
PROTOCOL_VERSION = (PROTOCOL_MAJOR, PROTOCOL_MINOR)
