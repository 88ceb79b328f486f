"""KILL-MID-APPEND: a writer SIGKILLed at random moments never damages earlier demonstrations."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from buffer_appender import demo
from buffer_helpers import core_buffer_class
from rarbot import constants as C
from rarbot.buffer import MemoryBuffer
from rarbot.buffer.synthetic import assert_demos_equal

APPENDER = Path(__file__).with_name("buffer_appender.py")


def _check(path: Path, before: dict[str, str]) -> dict[str, str]:
    b = MemoryBuffer.open(path, verify=True)  # raises if the manifest or any listed file is bad
    now = {e.name: e.sha256 for e in b.entries}
    assert before.items() <= now.items(), "an earlier demonstration changed or vanished"
    for e in b.entries:  # new ones compared in full; earlier ones by their verified sha256
        if e.name not in before:
            assert_demos_equal(demo(int(e.object_id.split("_")[1])), b.load(e.name))
    for f in b.ignored:  # only a temporary or an orphan renamed before its manifest update
        assert f.startswith(C.BUFFER_TMP_PREFIX) or f.startswith("demo_"), f
    return now


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["python", "cpp"])
def test_kill_mid_append(tmp_path, kind):
    if kind == "cpp":
        core_buffer_class()  # fail clearly if the extension is missing
    MemoryBuffer.create(tmp_path)
    rng = random.Random(1234)
    seen: dict[str, str] = {}
    kills_mid_write = 0
    for trial in range(4):
        child = subprocess.Popen(
            [sys.executable, str(APPENDER), str(tmp_path), str(1000 * trial), kind],
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        assert child.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 0.4))
        child.send_signal(signal.SIGKILL)
        child.wait(10)
        kills_mid_write += any(p.name.startswith(C.BUFFER_TMP_PREFIX) for p in tmp_path.iterdir())
        seen = _check(tmp_path, seen)
    assert len(seen) > 0  # the writer did commit demonstrations between kills
    # a temporary left by a kill is ignored and the buffer stays appendable
    assert MemoryBuffer.open(tmp_path).append(demo(99999)).startswith("demo_")
    print(f"{len(seen)} demos committed, {kills_mid_write} kills left a temporary file")
