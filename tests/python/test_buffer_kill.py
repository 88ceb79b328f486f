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
from rarbot.testing.random_demos import assert_demos_equal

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


# Kills that must land inside a write (a new temporary left behind) for the test to count: a
# kill between writes proves nothing about a torn write. Trials are repeated until that many
# landed, at most MAX_TRIALS times (each trial is one child and up to 0.4 s).
KILLS_MID_WRITE = 3
MAX_TRIALS = 40


def _temporaries(path: Path) -> set[str]:
    return {p.name for p in path.iterdir() if p.name.startswith(C.BUFFER_TMP_PREFIX)}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["python", "cpp"])
def test_kill_mid_append(tmp_path, kind):
    if kind == "cpp":
        core_buffer_class()  # fail clearly if the extension is missing
    MemoryBuffer.create(tmp_path)
    rng = random.Random(1234)
    seen: dict[str, str] = {}
    kills_mid_write = trials = 0
    while trials < MAX_TRIALS and (trials < 4 or kills_mid_write < KILLS_MID_WRITE):
        before = _temporaries(tmp_path)
        child = subprocess.Popen(
            [sys.executable, str(APPENDER), str(tmp_path), str(1000 * trials), kind],
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        assert child.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 0.4))
        child.send_signal(signal.SIGKILL)
        child.wait(10)
        trials += 1
        kills_mid_write += bool(_temporaries(tmp_path) - before)  # this kill tore a write
        seen = _check(tmp_path, seen)
    assert kills_mid_write >= KILLS_MID_WRITE, (
        f"only {kills_mid_write} of {trials} kills landed inside a write"
    )
    assert len(seen) > 0  # the writer did commit demonstrations between kills
    # a temporary left by a kill is ignored and the buffer stays appendable
    assert MemoryBuffer.open(tmp_path).append(demo(99999)).startswith("demo_")
