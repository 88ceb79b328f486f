"""Regenerates the checked-in Python code of proto/rarbot/robot/v1/robot.proto.

    python -m rarbot.robots.proto.regenerate            # rewrites python/rarbot/robots/proto/
    python -m rarbot.robots.proto.regenerate --out DIR  # writes elsewhere (the drift test)

grpc_tools.protoc names the output after the proto's package path (rarbot/robot/v1/...) and
makes robot_pb2_grpc import ``rarbot.robot.v1.robot_pb2``; this script flattens the files into
one directory and makes that import package-relative, so ``from rarbot.robots.proto import
robot_pb2_grpc`` works. The proto keeps its full name in the descriptor pool (no clash with
another "robot.proto")."""

from __future__ import annotations

import argparse
import sys
import tempfile
from importlib import resources
from pathlib import Path

PROTO_NAME = "rarbot/robot/v1/robot.proto"
GENERATED = ("robot_pb2.py", "robot_pb2.pyi", "robot_pb2_grpc.py")
_ABSOLUTE_IMPORT = "from rarbot.robot.v1 import robot_pb2 as"
_RELATIVE_IMPORT = "from . import robot_pb2 as"


def package_dir() -> Path:
    """Where the checked-in files live (this package)."""
    return Path(__file__).resolve().parent


def default_proto_root() -> Path:
    """proto/ at the repository root (python/rarbot/robots/proto/ is four levels below it)."""
    return package_dir().parents[3] / "proto"


def generate(out_dir: Path, proto_root: Path | None = None) -> list[Path]:
    """Writes GENERATED into out_dir from proto_root/PROTO_NAME; returns their paths."""
    from grpc_tools import protoc

    proto_root = Path(proto_root or default_proto_root())
    source = proto_root / PROTO_NAME
    if not source.is_file():
        raise FileNotFoundError(
            f"regenerate: {source} not found (expected the repository's proto/ directory; "
            "pass --proto-root)"
        )
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    well_known = resources.files("grpc_tools") / "_proto"
    with tempfile.TemporaryDirectory(prefix="rarbot-protoc-") as tmp:
        argv = [
            "grpc_tools.protoc",
            f"-I{proto_root}",
            f"-I{well_known}",
            f"--python_out={tmp}",
            f"--pyi_out={tmp}",
            f"--grpc_python_out={tmp}",
            PROTO_NAME,
        ]
        if protoc.main(argv) != 0:
            raise RuntimeError(f"regenerate: grpc_tools.protoc failed on {source}")
        written = []
        for name in GENERATED:
            text = (Path(tmp) / Path(PROTO_NAME).parent / name).read_text()
            if name == "robot_pb2_grpc.py":
                if _ABSOLUTE_IMPORT not in text:
                    raise RuntimeError(
                        f"regenerate: {name}: expected the line {_ABSOLUTE_IMPORT!r} from "
                        "grpc_tools (a new grpcio-tools writes its import differently)"
                    )
                text = text.replace(_ABSOLUTE_IMPORT, _RELATIVE_IMPORT)
            path = out_dir / name
            path.write_text(text)
            written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rarbot.robots.proto.regenerate")
    parser.add_argument("--out", type=Path, default=package_dir(), help="output directory")
    parser.add_argument("--proto-root", type=Path, default=None, help="directory holding rarbot/")
    args = parser.parse_args(argv)
    for path in generate(args.out, args.proto_root):
        print(f"regenerate: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
