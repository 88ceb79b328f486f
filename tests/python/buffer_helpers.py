"""Shared helpers of the buffer tests: the C++ buffer class, tiny buffers, file damage."""

from __future__ import annotations

from pathlib import Path

import pytest

from rarbot.buffer import MemoryBuffer
from rarbot.testing.random_demos import random_demonstration


def core_buffer_class():
    """rarbot._core.MemoryBuffer; the extension is built by `make install` (fails loudly if not)."""
    import rarbot

    core = rarbot._core
    if core is None:
        pytest.fail(f"rarbot._core did not import: {getattr(rarbot, '_core_import_error', '?')}")
    return core.MemoryBuffer


def make_buffer(path: Path, n: int = 3, **kw) -> MemoryBuffer:
    b = MemoryBuffer.create(path)
    for i in range(n):
        b.append(random_demonstration(i, **kw))
    return b


def flip_bytes(path: Path, positions: list[int], xor: int = 0x5A) -> None:
    data = bytearray(path.read_bytes())
    for p in positions:
        data[p % len(data)] ^= xor
    path.write_bytes(bytes(data))
