"""rarbot.buffer: the memory buffer of demonstrations (paper Sec. III-C), read and written with h5py.

One directory per buffer: manifest.json, one HDF5 file per demonstration (demo_00000.h5) and
features/<encoder>@<hash12>.h5. The C++ rarbot::MemoryBuffer (rarbot._core.MemoryBuffer)
reads and writes the same files. Key strings live in rarbot.constants.
"""

from rarbot.buffer.demo_file import (
    ObservationBatch,
    read_demo_file,
    read_demo_header,
    write_demo_file,
)
from rarbot.buffer.demonstration import Demonstration
from rarbot.buffer.errors import (
    BufferError,
    BufferExistsError,
    BufferIOError,
    BufferNotFoundError,
    CorruptFileError,
    InvalidValueError,
    ManifestError,
    SchemaVersionError,
    ShapeError,
)
from rarbot.buffer.features import feature_key
from rarbot.buffer.manifest import DemoEntry
from rarbot.buffer.memory_buffer import MemoryBuffer

__all__ = [
    "BufferError",
    "BufferExistsError",
    "BufferIOError",
    "BufferNotFoundError",
    "CorruptFileError",
    "DemoEntry",
    "Demonstration",
    "InvalidValueError",
    "ManifestError",
    "MemoryBuffer",
    "ObservationBatch",
    "SchemaVersionError",
    "ShapeError",
    "feature_key",
    "read_demo_file",
    "read_demo_header",
    "write_demo_file",
]
