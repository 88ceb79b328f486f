"""The checked-in Python code of proto/rarbot/robot/v1/robot.proto is what grpc_tools generates
from it now: the proto and the stubs cannot drift apart."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("grpc_tools")

from rarbot.robots.proto import regenerate  # noqa: E402


def test_checked_in_stubs_match_the_proto(tmp_path: Path):
    written = regenerate.generate(tmp_path)
    assert sorted(p.name for p in written) == sorted(regenerate.GENERATED)
    for path in written:
        checked_in = regenerate.package_dir() / path.name
        assert checked_in.is_file(), f"{checked_in} is missing: run python -m {regenerate.__name__}"
        assert path.read_text() == checked_in.read_text(), (
            f"{checked_in} differs from what {regenerate.PROTO_NAME} generates: "
            f"run python -m {regenerate.__name__} (and commit the result)"
        )


def test_stubs_import_as_a_package_and_name_the_services():
    from rarbot.robots.proto import robot_pb2, robot_pb2_grpc

    services = robot_pb2.DESCRIPTOR.services_by_name
    assert set(services) == {"Robot", "SimControl"}
    assert robot_pb2.DESCRIPTOR.name == regenerate.PROTO_NAME  # full name in the pool
    assert hasattr(robot_pb2_grpc, "RobotStub") and hasattr(robot_pb2_grpc, "SimControlStub")
    methods = {m.name for m in services["Robot"].methods}
    assert {"Info", "Observe", "MoveTo", "StreamTwists", "Stop", "Heartbeat"} <= methods


def test_missing_proto_is_named(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="robot.proto"):
        regenerate.generate(tmp_path / "out", proto_root=tmp_path / "nowhere")
