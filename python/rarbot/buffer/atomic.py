"""Crash-safe file replacement and the appenders' lock.

A file is written under a temporary name in its final directory, fsync'ed, renamed over the
final name (atomic on POSIX) and the directory fsync'ed, so readers see either the old or the
new file, never a partial one, whatever moment the writer is killed at.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

from rarbot import constants as C
from rarbot.buffer.errors import BufferIOError
from rarbot.weights.hashing import sha256_file as sha256_file  # the buffer's checksums


def fsync_path(path: Path) -> None:
    """fsync a file or a directory by path."""
    flags = os.O_RDONLY | (os.O_DIRECTORY if path.is_dir() else 0)
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def temp_name(final: Path) -> Path:
    """A unique temporary name beside `final`, recognisable (and ignored) by readers."""
    return final.parent / f"{C.BUFFER_TMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{final.name}"


@contextlib.contextmanager
def atomic_path(final: Path) -> Iterator[Path]:
    """Yields a temporary path to write; on success it replaces `final` durably."""
    tmp = temp_name(final)
    try:
        yield tmp
        fsync_path(tmp)
        os.replace(tmp, final)
        fsync_path(final.parent)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BufferIOError(
            final, "write", "a durable atomic replace", f"{type(exc).__name__}: {exc}"
        ) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(final: Path, data: bytes) -> None:
    with atomic_path(final) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


@contextlib.contextmanager
def buffer_lock(directory: Path) -> Iterator[None]:
    """Exclusive flock on <buffer>/.lock (the C++ MemoryBuffer takes the same lock)."""
    path = directory / C.BUFFER_LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise BufferIOError(path, "lock", "a lock file that can be opened", exc) from exc
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the flock
