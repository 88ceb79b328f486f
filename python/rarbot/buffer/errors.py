"""Errors of the memory buffer. Each names the file, the field, what was expected and what was found."""

from __future__ import annotations

import os


class BufferError(Exception):  # noqa: A001 - the name the API promises; shadows the builtin here only
    """Any problem with a memory buffer (a bad value, a corrupt file, an I/O failure)."""

    def __init__(self, path: str | os.PathLike, field: str, expected: str, got: object):
        self.path = str(path)
        self.field = field
        self.expected = expected
        self.got = got
        super().__init__(f"{self.path}: {field}: expected {expected}, got {got}")

    def __reduce__(self):  # picklable across processes (multiprocessing data loaders)
        return (type(self), (self.path, self.field, self.expected, self.got))


class ShapeError(BufferError, ValueError):
    """An array has the wrong shape or dtype."""


class InvalidValueError(BufferError, ValueError):
    """A value is out of range: NaN, negative dt, gripper outside [0, 1], unknown split..."""


class CorruptFileError(BufferError):
    """A file cannot be parsed: truncated, flipped bytes, checksum mismatch, missing fields."""


class SchemaVersionError(BufferError):
    """A file was written by a format or schema version this code does not know."""


class ManifestError(CorruptFileError):
    """manifest.json is malformed or disagrees with the files it lists."""


class BufferIOError(BufferError, OSError):
    """The operating system refused an operation (open, write, fsync, rename, lock)."""


class BufferNotFoundError(BufferError, LookupError):
    """An unknown demonstration name or feature key, or a directory that is not a buffer."""


class BufferExistsError(BufferError, FileExistsError):
    """create() on a directory that already holds data."""
