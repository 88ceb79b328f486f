"""Property: random byte flips / truncations of a valid demonstration file either load or raise
a BufferError, in both readers (h5py and C++), never another exception type or a crash."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from buffer_helpers import core_buffer_class, make_buffer
from rarbot.buffer import BufferError, MemoryBuffer, read_demo_file

SETTINGS = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pristine")
    make_buffer(root, n=1, height=8, width=8, num_observations=2, num_steps=3)
    return root


damage = st.tuples(
    st.lists(
        st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)), min_size=0, max_size=12
    ),
    st.one_of(st.none(), st.floats(0, 1, exclude_max=True)),
).filter(lambda d: d[0] or d[1] is not None)


def _damaged_copy(pristine: Path, dst: Path, flips, truncate) -> Path:
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(pristine, dst)
    path = dst / "demo_00000.h5"
    data = bytearray(path.read_bytes())
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    if truncate is not None:
        data = data[: int(truncate * len(data))]
    path.write_bytes(bytes(data))
    return path


@SETTINGS
@given(damage)
def test_python_reader_never_crashes(pristine, tmp_path, d):
    path = _damaged_copy(pristine, tmp_path / "buf", *d)
    try:
        read_demo_file(path)
        MemoryBuffer.open(path.parent).load("demo_00000")
    except BufferError:
        pass


@SETTINGS
@given(damage)
def test_cpp_reader_never_crashes(pristine, tmp_path, d):
    core = core_buffer_class()
    path = _damaged_copy(pristine, tmp_path / "buf", *d)
    try:
        core.open(path.parent).load("demo_00000")
    except BufferError:
        pass
