"""The scene process's wire format: one request, one reply, on a loopback TCP connection.

A message is a 4-byte big-endian length, that many bytes of JSON (the header), then
``header["nbytes"]`` bytes of payload (raw image planes; 0 when absent). Standard library only:
the scene process imports this file by path (it must never import ``rarbot``, whose ``_core``
links another MuJoCo than the one franky-sim brings)."""

from __future__ import annotations

import json
import socket
import struct
from typing import Any

_LEN = struct.Struct(">I")
MAX_HEADER_BYTES = 1 << 20
MAX_PAYLOAD_BYTES = 256 << 20  # a 1920x1080 RGB-D frame is 14 MiB


class IpcError(ConnectionError):
    """The peer closed the connection or sent something that is not a message."""


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    chunks = bytearray()
    while len(chunks) < n:
        chunk = sock.recv(min(n - len(chunks), 1 << 20))
        if not chunk:
            raise IpcError(f"connection closed after {len(chunks)} of {n} bytes")
        chunks += chunk
    return bytes(chunks)


def send_message(sock: socket.socket, header: dict[str, Any], payload: bytes = b"") -> None:
    header = dict(header, nbytes=len(payload))
    data = json.dumps(header, separators=(",", ":")).encode()
    # One sendall of the concatenation: two small writes would meet Nagle's delay.
    sock.sendall(_LEN.pack(len(data)) + data + payload)


def recv_message(sock: socket.socket) -> tuple[dict[str, Any], bytes]:
    (n,) = _LEN.unpack(_recv_exact(sock, _LEN.size))
    if n > MAX_HEADER_BYTES:
        raise IpcError(f"header of {n} bytes (expected <= {MAX_HEADER_BYTES}): not this protocol")
    try:
        header = json.loads(_recv_exact(sock, n))
    except ValueError as exc:
        raise IpcError(f"header is not JSON: {exc}") from exc
    if not isinstance(header, dict):
        raise IpcError(f"header: expected a JSON object, got {type(header).__name__}")
    nbytes = int(header.get("nbytes", 0))
    if not 0 <= nbytes <= MAX_PAYLOAD_BYTES:
        raise IpcError(f"payload of {nbytes} bytes (expected 0..{MAX_PAYLOAD_BYTES})")
    return header, _recv_exact(sock, nbytes) if nbytes else b""


def split_address(address: str, what: str) -> tuple[str, int]:
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"{what}: expected HOST:PORT (e.g. 127.0.0.1:50061), got {address!r}")
    return host, int(port)


# rarbot's end-effector frame E on the Franka Hand, shared by the scene and the driver: E is
# the TCP (franky's end_effector_pose, 0.1034 m below the flange on the hand's axis) turned by
# E_YAW_IN_TCP about z (rarbot's fingers close along x_E, the Franka Hand's along the TCP's y)
# and raised by E_ABOVE_TCP_M (rarbot's E origin is the finger base: the Franka Hand's finger
# joints sit 0.0584 m below the hand frame, the TCP 0.1034 m; its fingertips then reach
# 0.054 m below E, rarbot's simulated ones 0.05 m).
E_YAW_IN_TCP = 1.5707963267948966
E_ABOVE_TCP_M = 0.045
TCP_IN_HAND_M = 0.1034
DEFAULT_CAMERA_PORT = 50061
